# quickstart_rta with a penalty on how much the filter corrects the policy's force: trained with
# the filter alone, the policy leaves the braking to it (without the filter it is lost in 99 % of
# its evaluation episodes; docs/results.md, "Safety"); the penalty asks it to fly safely itself.
name: quickstart_rta_penalty
description: quickstart_rta, with a reward of -0.1 per N of the filter's correction at each step.
extends: quickstart_rta.yaml

env:
  rewards:
    meddling: {plugin: weighted_signal, source: rta.correction, weight: -0.1}   # per N corrected, each step (-0.01: results/ablations/quickstart_rta_penalty_0.01)
