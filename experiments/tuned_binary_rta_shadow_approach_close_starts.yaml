# Issue 10's aim, aimed at how rare the states before a crash are: traced, the shadow-mode
# policies crash in early dives (a start at 90-100 m, 20-30 of the 99 points seen, 0.3-0.4 m/s
# inbound with no braking), in 2-5 % of the training episodes, so PPO meets the braking problem a
# few times an iteration at most, and neither better inputs (_closest, _approach), a wall at the
# safe set's edge (_wall), a teacher (_teacher) nor a longer horizon (_gamma) made it learn it
# (docs/results.md, "Safety"). Here the training episodes start from a wider box than the
# paper's, 20-100 m from the chief's centre at up to 0.5 m/s in any direction, so that about half
# the starts inside 50 m close on the chief fast enough to need braking; the in-training and the
# final evaluations start from the paper's box (50-100 m, up to 0.3 m/s). Everything else is
# tuned_binary_rta_shadow_approach (the range and range rate observed, shadow mode, -0.1 per N).
# Trained into runs/row_shadow and evaluated alone (1,000 episodes per seed) and guarded by
#   .venv/bin/corl-inspect train experiments/tuned_binary_rta_shadow_approach_close_starts.yaml --output runs/row_shadow
#   .venv/bin/corl-inspect evaluate runs/row_shadow/tuned_binary_rta_shadow_approach_close_starts --episodes 1000
name: tuned_binary_rta_shadow_approach_close_starts
description: tuned_binary_rta_shadow_approach trained from starts 20-100 m at up to 0.5 m/s, evaluated from the paper's.
extends: tuned_binary_rta_shadow_approach.yaml

env:
  simulator:
    initial:
      radius: [20.0, 100.0]   # m (the paper's: 50-100)
      speed: [0.0, 0.5]       # m/s (the paper's: 0-0.3)

training:
  seeds: [0, 1]
  evaluation:
    overrides: [env.rewards.delta_v.weight=0.1, "env.simulator.initial.radius=[50.0, 100.0]",
                "env.simulator.initial.speed=[0.0, 0.3]"]
