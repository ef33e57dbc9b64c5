# Issue 10's aim, aimed at the hurry: the policies' crashes alone come early (the 288 crashes of
# tuned_binary_rta_shadow_vf's 5,000 evaluation episodes: after 31 steps in the median, 18 to 98 for
# the middle 80 %, with 19-31 of the 99 points inspected for the middle half), a dive toward the
# chief from the 50-100 m start at 0.3-0.6 m/s. With gamma 0.99 and 10-second steps, a point
# inspected 100 steps (1,000 s) later is worth a third of one inspected now, so the return pays for
# haste, and the crash that haste risks costs -1 once. Here the discount is 0.995 (a third after 220
# steps) and 0.999 (after 1,100, about the episode's limit), as a grid on seeds 0 and 1 of
# tuned_binary_rta_shadow (shadow mode, -0.1 per N the filter would have corrected), nothing else
# changed. Trained and evaluated by
#   .venv/bin/corl-inspect train experiments/tuned_binary_rta_shadow_gamma.yaml --output runs/row_shadow
#   .venv/bin/corl-inspect evaluate runs/row_shadow/tuned_binary_rta_shadow_gamma --episodes 1000 --output OUT
# (alone: one folder per variant under OUT), and guarded with --set env.filters.rta.shadow=false.
name: tuned_binary_rta_shadow_gamma
description: tuned_binary_rta_shadow with a longer discount horizon (gamma 0.995 and 0.999, a grid).
extends: tuned_binary_rta_shadow.yaml

algorithm:
  gamma: 0.995

grid:
  algorithm.gamma: [0.995, 0.999]

training:
  seeds: [0, 1]
