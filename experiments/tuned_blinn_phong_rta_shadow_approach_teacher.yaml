# tuned_binary_rta_shadow_approach_teacher for the Blinn-Phong model (a lit point counts only if
# its Blinn-Phong intensity is usable), as tuned_blinn_phong_rta_shadow_closest is
# tuned_binary_rta_shadow_closest's: shadow mode, -0.1 per N the filter would have corrected, the
# range and range rate observed, the filter teaching at weight 1.
#   .venv/bin/corl-inspect train experiments/tuned_blinn_phong_rta_shadow_approach_teacher.yaml --output runs/row_shadow
#   .venv/bin/corl-inspect evaluate runs/row_shadow/tuned_blinn_phong_rta_shadow_approach_teacher --episodes 1000
name: tuned_blinn_phong_rta_shadow_approach_teacher
description: tuned_binary_rta_shadow_approach_teacher with the Blinn-Phong camera.
extends: tuned_binary_rta_shadow_approach_teacher.yaml

env:
  sensors:
    camera: !include parts/camera_blinn_phong.yaml

training:
  seeds: [0, 1]   # a probe of two seeds first
