# tuned_binary with the Blinn-Phong illumination model (the paper's second setup), and a thruster
# deadband of 0.05: commands below 5 % of full thrust fire nothing. Without it about 40 % of the
# evaluation delta-V went to commands below 0.03 N (the Gaussian's mean is never exactly zero) and
# delta-V stayed 10 % below the paper's, not 20 %. Every force it lets through is one the paper's
# thrusters give, so it is part of the controller, not a change of the plant. The binary model
# trains without it: there it made the deterministic policy drift away (docs/results.md).
name: tuned_blinn_phong
description: tuned_binary with the Blinn-Phong camera and a thruster deadband of 0.05.
extends: tuned_binary.yaml

env:
  actuators:
    thrusters: {deadband: 0.05}   # fraction of max_thrust
  sensors:
    camera: !include parts/camera_blinn_phong.yaml

training:
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]   # the paper's ten (tuned_binary runs five)
