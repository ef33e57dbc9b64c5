# Issue 10's aim, aimed at what the shadow policies' crashes show: traced, seed 0 of
# tuned_binary_rta_shadow closes on the chief head-on at 0.3 m/s with a few hundredths of a newton
# of thrust while its critic values the state like any other (V about +3 at 23 m, a step before
# the crash): a head-on approach and a fly-by share their range and closing speed, and differ in
# where the coasting path passes the chief. This is tuned_binary_rta_shadow with that in the
# observation (13 values instead of 11): the least distance to the chief's centre on the
# straight coasting path of the next 300 s, and when it comes. Nothing else changed.
# `make safety-shadow-tuned_binary_rta_shadow_closest` trains it into runs/row_shadow and
# evaluates it alone and guarded (two seeds: TRAIN_ARGS="--seeds 0 1").
name: tuned_binary_rta_shadow_closest
description: tuned_binary_rta_shadow with the closest approach of the coasting path in the observation.
extends: tuned_binary_rta_shadow.yaml

env:
  sensors:
    closest: {plugin: closest_approach, position: position.value, velocity: velocity.value, horizon: 300.0}  # s
  observation:
    closest_distance: {plugin: scaled, source: closest.distance, scale: 0.01}          # / 100 m
    closest_time: {plugin: scaled, source: closest.time, scale: 0.0033333333333333335}  # / 300 s
