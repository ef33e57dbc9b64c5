# Issue 10's aim, aimed at the braking failure itself: the policies trained in shadow mode crash
# alone by flying in at 0.3-0.4 m/s without braking (docs/results.md, "Safety"), a mistake about
# the one distance and closing speed that decide a crash, which the network sees only spread over
# six Cartesian values. This is tuned_binary_rta_shadow with the range |p| and the range rate
# p.v/|p| added to the observation (13 values instead of 11), nothing else changed.
# `make safety-shadow-tuned_binary_rta_shadow_approach` trains it into runs/row_shadow and
# evaluates it alone and guarded.
name: tuned_binary_rta_shadow_approach
description: tuned_binary_rta_shadow with the range and range rate to the chief in the observation.
extends: tuned_binary_rta_shadow.yaml

env:
  sensors:
    approach: {plugin: approach, position: position.value, velocity: velocity.value}
  observation:
    range: {plugin: scaled, source: approach.range, scale: 0.01}             # / 100 m
    range_rate: {plugin: scaled, source: approach.range_rate, scale: 2.0}    # / 0.5 m/s
