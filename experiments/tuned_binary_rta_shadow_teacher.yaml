# Issue 10's aim, aimed at how PPO learns to brake: traced, the shadow-mode policies fly their
# crashes on purpose, with a noise of a few hundredths of a newton at the end of training, far below
# the braking that would have kept them inside the safe set, and neither better inputs
# (tuned_binary_rta_shadow_closest, _approach) nor ending the episode at the safe set's edge
# (_wall) changed that (docs/results.md, "Why they crash"). Here the filter teaches instead of
# only penalising: on every training step where it would have changed the force, the loss also
# pulls the policy's mean action toward the action of the force it would allow (`algorithm.
# imitation`, weight x the squared distance in action units), a gradient toward braking that does
# not wait for exploration to find it. The filter still only shadows (the policy's own force
# reaches the plant), the penalty stays. A grid, so trained and evaluated (each variant in turn,
# into runs/row_shadow/tuned_binary_rta_shadow_teacher/weight=W/eval/) by
#   .venv/bin/corl-inspect train experiments/tuned_binary_rta_shadow_teacher.yaml --output runs/row_shadow
#   .venv/bin/corl-inspect evaluate runs/row_shadow/tuned_binary_rta_shadow_teacher --episodes 1000
# (results/safety/tuned_binary_rta_shadow_teacher_1000_episodes/). The weight: the term's pull, 2 x weight
# x the gap (a few tenths of an action unit), against PPO's own on the same step (the return's
# slope in the action, up to a few units next to the chief); both 1 and 10 as a grid, seed 0.
name: tuned_binary_rta_shadow_teacher
description: tuned_binary_rta_shadow with the filter teaching its allowed force (imitation term in the loss).
extends: tuned_binary_rta_shadow.yaml

algorithm:
  imitation: {filter: rta, weight: 10.0}

grid:
  algorithm.imitation.weight: [1.0, 10.0]

training:
  seeds: [0]
