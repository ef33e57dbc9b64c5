# The smoke experiment plus plugins from a file beside this one (speed.py; docs/plugins.md): a
# speed sensor, a penalty above 1 m/s and an episode end above 4 m/s. `plugins:` adds to the
# list of the file it extends, and a file path is relative to this file, so this folder can be
# copied anywhere with the experiments it extends.
name: speed_limit
description: smoke, with a speed penalty and a speed done from a plugin file outside the package.
extends: ../smoke.yaml
plugins: [speed.py]

env:
  sensors:
    speed: {plugin: speed, source: sim.velocity}
  dones:
    too_fast: {plugin: too_fast, source: speed.speed, limit: 4.0}       # m/s
  rewards:
    over_speed: {plugin: over_speed, source: speed.speed, limit: 1.0, weight: 0.01}   # per m/s, each step
