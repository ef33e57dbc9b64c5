# The run-time-assurance filter on the thrusters (docs/safety.md): included under env.filters.
# The plant, the thrust limit and the radii come from the simulator, the thrusters and the
# crash and lost dones, the speed limit's slope v1 = 2n from the simulator's mean motion; only the
# filter's own constants are here.
rta:
  plugin: inspection_rta
  control: thrusters.force
  position: sim.position
  velocity: sim.velocity
  crash: crash                 # keeps |p| >= chief radius + crash buffer (15 m)
  lost: lost                   # keeps |p| <= lost distance (800 m)
  speed_limit:
    base: 0.2                  # v0, m/s
  brake_margin: 0.1            # eps, N held in reserve for braking
  rest_margin: 0.5             # delta, m: a braked deputy rests this far inside the shell
