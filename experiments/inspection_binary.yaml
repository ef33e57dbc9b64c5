# The paper's first setup: inspection of a spherical chief with the binary ray illumination model.
# Every constant of the task lives here (shared/SPEC.md is the source of each value).
name: inspection_binary
description: Deputy under Clohessy-Wiltshire dynamics inspects 99 points of a sunlit sphere (binary ray model).
plugins: [plugins.inspection]

env:
  simulator:
    plugin: cw_inspection
    mean_motion: 0.001027      # n, rad/s
    mass: 12.0                 # deputy mass, kg
    step_size: 10.0            # dt, s
    chief_radius: 10.0         # r_c, m
    num_points: 100            # requested; Deserno's construction gives 99
    sun_distance: 1.496e+11    # 1 AU, m
    initial:
      radius: [50.0, 100.0]    # m
      speed: [0.0, 0.3]        # m/s
      sun_angle: [0.0, 6.283185307179586]  # rad

  actuators:
    thrusters: {plugin: thrusters, max_thrust: 1.0}   # N per axis

  sensors:   # run in this order; a sensor may read those above it
    position: {plugin: sim_state, field: position}
    velocity: {plugin: sim_state, field: velocity}
    sun: {plugin: sim_state, field: sun_angle}
    camera:
      plugin: inspection_camera
      illumination: {model: binary}
    cluster:   # the paper's: a fresh k-means of the uninspected set at each change (incremental: O(N), docs/performance.md)
      {plugin: uninspected_cluster, camera: camera, points_per_cluster: 10, max_iterations: 100, method: exact}

  observation:   # [x, y, z, vx, vy, vz, th_S, P_i, P_cx, P_cy, P_cz], scaled for the network
    position: {plugin: scaled, source: position.value, scale: 0.01}          # / 100 m
    velocity: {plugin: scaled, source: velocity.value, scale: 2.0}           # / 0.5 m/s
    sun_angle: {plugin: scaled, source: sun.value, scale: 0.15915494309189535}  # / 2 pi
    inspected: {plugin: scaled, source: camera.inspected_count, scale: high}  # / number of points
    cluster: {plugin: scaled, source: cluster.direction, scale: 1.0}

  dones:   # the first that fires names the outcome
    crash: {plugin: crash, source: position.value, buffer: 5.0}       # |p| < r_c + 5 m
    lost: {plugin: lost, source: position.value, max_distance: 800.0}  # |p| > 800 m
    success: {plugin: all_inspected, camera: camera}
    timeout: {plugin: max_steps, steps: 1224}                          # two Sun orbits, truncation

  rewards:
    observed_points: {plugin: observed_points, source: camera.new_points, weight: 0.1}
    delta_v: {plugin: delta_v, source: sim.delta_v, weight: 0.001}     # curriculum start
    crash: {plugin: done_reward, done: crash, value: -1.0}

  info:   # raw (unscaled) quantities in every step's info
    position: sim.position
    velocity: sim.velocity
    sun_angle: sim.sun_angle
    sun_direction: sim.sun_direction
    points_inspected: camera.inspected_count
    inspected_fraction: camera.inspected_fraction
    delta_v: sim.delta_v
    time: sim.time

metrics:   # per-episode metrics, logged by name in rollouts, training and evaluation
  inspected_fraction: {info: inspected_fraction, reduce: last, label: "inspected [%]", scale: 100, better: higher}
  points_inspected: {info: points_inspected, reduce: last, label: "points inspected", better: higher}
  delta_v: {info: delta_v, reduce: sum, label: "delta-V [m/s]", better: lower}   # total of the episode
  duration: {info: time, reduce: last, label: "episode length [s]", better: lower}

report:
  status: [inspected_fraction, delta_v]   # the last in-training evaluation, in the sweep's status table
  episode:   # what the episode figure and animation draw (info keys and signals)
    position: position                 # info key, m
    velocity: velocity                 # info key, m/s
    progress: inspected_fraction       # info key, shown in %
    light_direction: sun_direction     # info key, unit vector
    points: camera.points              # signal (E, N, 3), m
    points_done: camera.inspected      # signal (E, N) bool

algorithm:   # RLlib PPO as the paper's reference configuration trained it (SPEC "Learning setup")
  lr: 5.0e-5
  gamma: 0.99
  lambda: 0.928544
  clip_param: 0.3
  vf_clip_param: 10.0
  kl_coeff: 0.2
  kl_target: 0.01
  entropy_coeff: 0.0
  train_batch_size: 1500
  minibatch_size: 1500
  num_epochs: 30
  hidden: [256, 256]          # actor and critic each
  activation: tanh
  separate_critic: true
  # The paper sampled with one remote runner; sampling in the trial's own process gives the
  # same data with one CPU per trial (two seeds at once on a 2-core machine).
  num_env_runners: 0
  num_envs_per_env_runner: 1

training:
  timesteps: 10000000         # env steps per seed
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
  checkpoint_every: 50        # iterations
  keep_checkpoints: 3
  evaluation:
    every: 10                 # iterations
    episodes: 10
    seed: 1000                # the same ten starts at every evaluation
    overrides: [env.rewards.delta_v.weight=0.1]
  curricula:
    delta_v_weight:           # SPEC "Delta-V weight curriculum"
      parameter: rewards.delta_v.weight
      metric: inspected_fraction
      raise_above: 0.9
      lower_below: 0.8
      step: 0.00005
      minimum: 0.001
      maximum: 0.1
      block_steps: 1500
