# The paper's final results (van Wijk et al., AAS 23-342; SPEC "The paper's final results"):
# IQM [95 % CI] over 10 seeds x 100 episodes after 10 M env steps per seed, in the units of
# `corl-inspect evaluate` (inspected in %, delta-V in m/s, episode length in s).
binary ray (paper):
  seeds: 10
  env_steps: 10000000
  inspected_fraction: [99.83, 99.74, 99.91]
  delta_v: [18.08, 17.80, 18.37]
  duration: [3217, 3199, 3236]
  return: [7.885, 7.856, 7.913]
Blinn-Phong (paper):
  seeds: 10
  env_steps: 10000000
  inspected_fraction: [98.82, 98.45, 99.13]
  delta_v: [16.25, 16.01, 16.50]
  duration: [3181, 3159, 3202]
  return: [7.890, 7.856, 7.921]
