# quickstart_rta_penalty with the Blinn-Phong illumination model (issue 10, row b at the
# quickstart's scale): the filter in the loop and a penalty on its corrections.
name: quickstart_blinn_phong_rta_penalty
description: quickstart_blinn_phong, with the inspection RTA filter in the loop and a reward of -0.1 per N of its correction.
extends: quickstart_blinn_phong.yaml

env:
  filters: !include parts/rta.yaml
  rewards:
    meddling: {plugin: weighted_signal, source: rta.correction, weight: -0.1}   # per N corrected, each step
