# The quickstart preset with the Blinn-Phong illumination model.
name: quickstart_blinn_phong
description: quickstart, but a lit point counts only if its Blinn-Phong intensity is usable.
extends: quickstart.yaml

env:
  sensors:
    camera: !include parts/camera_blinn_phong.yaml
