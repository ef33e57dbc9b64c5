# The inspection camera with the Blinn-Phong ("spectral") illumination model and the paper's
# material and thresholds (SPEC "Inspection of a point"). Included by experiments, not one itself.
plugin: inspection_camera
illumination:
  model: blinn_phong
  light: {ambient: [1.0, 1.0, 1.0], diffuse: [1.0, 1.0, 1.0], specular: [1.0, 1.0, 1.0]}
  material: {ambient: [0.4, 0.4, 0.4], diffuse: [0.1, 0.1, 0.1], specular: [1.0, 1.0, 1.0], shininess: 100.0}
  too_dark: 0.2
  too_bright: 0.83
