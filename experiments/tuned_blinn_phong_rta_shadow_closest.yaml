# tuned_binary_rta_shadow_closest for the Blinn-Phong model (a lit point counts only if its
# Blinn-Phong intensity is usable), as tuned_blinn_phong_rta_penalty is tuned_binary_rta_penalty's:
# shadow mode, -0.1 per N the filter would have corrected, and the closest approach of the
# coasting path in the observation. `make safety-shadow-tuned_blinn_phong_rta_shadow_closest`.
name: tuned_blinn_phong_rta_shadow_closest
description: tuned_binary_rta_shadow_closest with the Blinn-Phong camera.
extends: tuned_binary_rta_shadow_closest.yaml

env:
  sensors:
    camera: !include parts/camera_blinn_phong.yaml
