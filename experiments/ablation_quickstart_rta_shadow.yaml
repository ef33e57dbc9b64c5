# Issue 10's aim, a policy trained with the filter that does not lean on it: the filter in shadow
# mode during training. The policy's own force goes to the plant (its crashes and departures end
# episodes, as without a filter), and the penalty of quickstart_rta_penalty is paid on the
# correction the filter would have made (-0.1 per N, each step), a dense warning before every
# unsafe command. Evaluated with the filter guarding (`--set env.filters.rta.shadow=false`) and
# as trained (the policy alone); docs/results.md, "Safety".
name: ablation_quickstart_rta_shadow
description: quickstart_rta_penalty with the filter in shadow mode, the penalty on its proposed correction.
extends: quickstart_rta_penalty.yaml

env:
  filters:
    rta: {shadow: true}
  rewards:
    meddling: {source: rta.proposed_correction}   # N the filter would have corrected, each step
