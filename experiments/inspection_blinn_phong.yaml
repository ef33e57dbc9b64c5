# The paper's second setup: the same task with the Blinn-Phong ("spectral") illumination model.
name: inspection_blinn_phong
description: As inspection_binary, but a lit point counts only if its Blinn-Phong intensity is usable.
extends: inspection_binary.yaml

env:
  sensors:
    camera:
      plugin: inspection_camera
      illumination:
        model: blinn_phong
        light: {ambient: [1.0, 1.0, 1.0], diffuse: [1.0, 1.0, 1.0], specular: [1.0, 1.0, 1.0]}
        material: {ambient: [0.4, 0.4, 0.4], diffuse: [0.1, 0.1, 0.1], specular: [1.0, 1.0, 1.0], shininess: 100.0}
        too_dark: 0.2
        too_bright: 0.83
