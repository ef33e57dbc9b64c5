# Issue 10's aim, shadow mode with a penalty that grows with the policy's inspection: the shadow
# recipe (-0.1 per N the filter would have corrected) whose weight falls by 0.0008 per 1500 env
# steps while the episodes inspect over 90 %, down to -0.5 per N, at the pace of the delta-V
# curriculum. A fixed -0.3 or -1 from the start turned policies timid before they had learnt to
# inspect (docs/results.md, "Safety"); this asks for caution only once they have.
# `make ablation-quickstart_rta_shadow_growing` trains it and evaluates it guarded and alone.
name: ablation_quickstart_rta_shadow_growing
description: ablation_quickstart_rta_shadow with the penalty on the proposed correction growing from -0.1 to -0.5 per N on a curriculum.
extends: ablation_quickstart_rta_shadow.yaml

training:
  curricula:
    meddling_weight:            # -0.0008 per 1.5 k env steps while the episodes inspect over 90 %
      parameter: rewards.meddling.weight
      metric: inspected_fraction
      raise_above: 0.9
      lower_below: 0.8
      step: -0.0008
      minimum: -0.5
      maximum: -0.1
      block_steps: 1500
