# The paper's second setup: the same task with the Blinn-Phong ("spectral") illumination model.
name: inspection_blinn_phong
description: As inspection_binary, but a lit point counts only if its Blinn-Phong intensity is usable.
extends: inspection_binary.yaml

env:
  sensors:
    camera: !include parts/camera_blinn_phong.yaml
