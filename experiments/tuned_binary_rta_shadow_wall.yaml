# Issue 10's aim, the filter's safe set as the wall: traced, the policies trained in shadow mode
# fly into the chief head-on at 0.3-0.6 m/s, thrusting inward, while their critic values the
# state like any other (V about +2 to +3 a step before the crash; docs/results.md, "Safety"): the
# few steps before a crash are too rare a sample (some 0.06 % of the training steps) for the critic
# to learn them. This is tuned_binary_rta_shadow, and a training episode also ends, with -1 as
# for a crash, on the step the filter would have had to correct the policy's force, i.e. when it
# leaves the filter's safe set (too fast for the speed limit, or unable to stop short of 15 m):
# many steps before a crash, and on every approach that would need the filter. A policy's
# starting noise (0.37 N) leaves the safe set within a few steps, so the wall rises on a
# curriculum: the episode ends where the correction would exceed 2 N at first (almost never),
# 0.004 N less per 1.5 k env steps while the episodes inspect over 90 %, down to any correction
# at all (0 N); an episode ended early inspects less, which holds the wall back. The evaluations,
# in training and after, run without that ending (`training.evaluation.overrides`), so the policy
# is measured as it flies alone, and guarded. `make safety-shadow-tuned_binary_rta_shadow_wall`.
name: tuned_binary_rta_shadow_wall
description: tuned_binary_rta_shadow, a training episode ending with -1 where the filter would correct the force.
extends: tuned_binary_rta_shadow.yaml

env:
  dones:   # the first that fires names the outcome: a crash or departure is named as such first
    unsafe: {plugin: signal_above, source: rta.proposed_correction, above: 2.0}   # N, lowered by the curriculum
  rewards:   # paid wherever the wall fires: a crash or departure on such a step pays both terms (-2)
    unsafe: {plugin: done_reward, done: unsafe, value: -1.0}

training:
  evaluation:
    overrides: [env.rewards.delta_v.weight=0.1, env.dones.unsafe.enabled=false]
  curricula:
    wall:   # -0.004 N per 1.5 k env steps while the episodes inspect over 90 %, from 2 N down to 0
      parameter: dones.unsafe.above
      metric: inspected_fraction
      raise_above: 0.9
      lower_below: 0.8
      step: -0.004
      minimum: 0.0
      maximum: 2.0
      block_steps: 1500
