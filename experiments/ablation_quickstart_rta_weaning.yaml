# Issue 10's aim (a policy trained with the filter that crashes in under 1 % of its episodes
# without it), by weaning: at first the filter guards every episode, so the policy learns to
# inspect without crashing; then, as its inspection gets good, a growing share of its episodes
# flies in shadow mode (its own force reaches the plant, its crashes and departures end episodes),
# until it flies alone. The penalty is paid on the correction the filter would have made, guarded
# or not (-0.1 per N, each step). In-training evaluation: the policy alone. Evaluated with the
# filter guarding and alone: `make ablation-quickstart_rta_weaning`; docs/results.md, "Safety".
name: ablation_quickstart_rta_weaning
description: quickstart_rta_penalty whose filter hands over to shadow mode episode by episode, on a curriculum.
extends: ablation_quickstart_rta_shadow.yaml

env:
  filters:
    rta: {shadow: false, shadow_fraction: 0.0}   # curriculum start: every episode guarded

training:
  evaluation:
    overrides: [env.rewards.delta_v.weight=0.1, env.filters.rta.shadow_fraction=1.0]   # the policy alone
  curricula:
    shadow_fraction:            # +0.05 per 20 k env steps while the episodes inspect over 90 %
      parameter: filters.rta.shadow_fraction
      metric: inspected_fraction
      raise_above: 0.9
      lower_below: 0.8
      step: 0.05
      minimum: 0.0
      maximum: 1.0
      block_steps: 20000
