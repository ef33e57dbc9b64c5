name: ablation_quickstart_rta_shadow_growing
description: ablation_quickstart_rta_shadow with the penalty on the proposed correction
  growing from -0.1 to -0.5 per N on a curriculum.
plugins:
- plugins.inspection
env:
  simulator:
    plugin: cw_inspection
    mean_motion: 0.001027
    mass: 12.0
    step_size: 10.0
    chief_radius: 10.0
    num_points: 100
    sun_distance: 149600000000.0
    initial:
      radius:
      - 50.0
      - 100.0
      speed:
      - 0.0
      - 0.3
      sun_angle:
      - 0.0
      - 6.283185307179586
  actuators:
    thrusters:
      plugin: thrusters
      max_thrust: 1.0
  sensors:
    position:
      plugin: sim_state
      field: position
    velocity:
      plugin: sim_state
      field: velocity
    sun:
      plugin: sim_state
      field: sun_angle
    camera:
      plugin: inspection_camera
      illumination:
        model: binary
    cluster:
      plugin: uninspected_cluster
      camera: camera
      points_per_cluster: 10
      max_iterations: 100
      method: exact
  observation:
    position:
      plugin: scaled
      source: position.value
      scale: 0.01
    velocity:
      plugin: scaled
      source: velocity.value
      scale: 2.0
    sun_angle:
      plugin: scaled
      source: sun.value
      scale: 0.15915494309189535
    inspected:
      plugin: scaled
      source: camera.inspected_count
      scale: high
    cluster:
      plugin: scaled
      source: cluster.direction
      scale: 1.0
  dones:
    crash:
      plugin: crash
      source: position.value
      buffer: 5.0
    lost:
      plugin: lost
      source: position.value
      max_distance: 800.0
    success:
      plugin: all_inspected
      camera: camera
    timeout:
      plugin: max_steps
      steps: 1224
  rewards:
    observed_points:
      plugin: observed_points
      source: camera.new_points
      weight: 0.1
    delta_v:
      plugin: delta_v
      source: sim.delta_v
      weight: 0.001
    crash:
      plugin: done_reward
      done: crash
      value: -1.0
    lost:
      plugin: done_reward
      done: lost
      value: -1.0
    meddling:
      plugin: weighted_signal
      source: rta.proposed_correction
      weight: -0.1
  info:
    position: sim.position
    velocity: sim.velocity
    sun_angle: sim.sun_angle
    sun_direction: sim.sun_direction
    points_inspected: camera.inspected_count
    inspected_fraction: camera.inspected_fraction
    delta_v: sim.delta_v
    time: sim.time
  filters:
    rta:
      plugin: inspection_rta
      control: thrusters.force
      position: sim.position
      velocity: sim.velocity
      crash: crash
      lost: lost
      speed_limit:
        base: 0.2
      brake_margin: 0.1
      rest_margin: 0.5
      shadow: true
metrics:
  inspected_fraction:
    info: inspected_fraction
    reduce: last
    label: inspected [%]
    scale: 100
    better: higher
  points_inspected:
    info: points_inspected
    reduce: last
    label: points inspected
    better: higher
  delta_v:
    info: delta_v
    reduce: sum
    label: delta-V [m/s]
    better: lower
  duration:
    info: time
    reduce: last
    label: episode length [s]
    better: lower
report:
  status:
  - inspected_fraction
  - delta_v
  episode:
    position: position
    velocity: velocity
    progress: inspected_fraction
    light_direction: sun_direction
    points: camera.points
    points_done: camera.inspected
algorithm:
  lr: 0.0003
  gamma: 0.99
  lambda: 0.928544
  clip_param: 0.3
  vf_clip_param: 10.0
  kl_coeff: 0.2
  kl_target: 0.01
  entropy_coeff: 0.0
  train_batch_size: 4000
  minibatch_size: 500
  num_epochs: 10
  hidden:
  - 256
  - 256
  activation: tanh
  separate_critic: true
  num_env_runners: 0
  num_envs_per_env_runner: 16
  initial_log_std: -1.0
training:
  timesteps: 1000000
  seeds:
  - 0
  checkpoint_every: 25
  keep_checkpoints: 3
  evaluation:
    every: 10
    episodes: 10
    seed: 1000
    overrides:
    - env.rewards.delta_v.weight=0.1
  curricula:
    delta_v_weight:
      parameter: rewards.delta_v.weight
      metric: inspected_fraction
      raise_above: 0.9
      lower_below: 0.8
      step: 0.0002
      minimum: 0.001
      maximum: 0.1
      block_steps: 1500
    meddling_weight:
      parameter: rewards.meddling.weight
      metric: inspected_fraction
      raise_above: 0.9
      lower_below: 0.8
      step: -0.0008
      minimum: -0.5
      maximum: -0.1
      block_steps: 1500
