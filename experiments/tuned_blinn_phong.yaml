# tuned_binary with the Blinn-Phong illumination model (the paper's second setup).
name: tuned_blinn_phong
description: tuned_binary, but a lit point counts only if its Blinn-Phong intensity is usable.
extends: tuned_binary.yaml

env:
  sensors:
    camera: !include parts/camera_blinn_phong.yaml

training:
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]   # the paper's ten (tuned_binary runs five)
