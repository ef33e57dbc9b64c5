# Issue 10's aim, aimed at why the critic never saw a crash coming: traced, the shadow policies'
# critic values each state of a head-on approach at +2 to +3 up to the step before the crash,
# where the return is about -1 (docs/results.md, "Why they crash"). RLlib's PPO clips the
# value function's *squared error* per sample at vf_clip_param (10, the paper's setting: an error
# above 3.16 gives no gradient at all), so exactly the samples that would teach the critic a
# crash (an error of 3 to 4) are the ones dropped. This is tuned_binary_rta_shadow with that clip
# out of the way (1000: an error up to 31, beyond any return of this task), nothing else changed.
# `make safety-shadow-tuned_binary_rta_shadow_vf` (the five seeds measured: TRAIN_ARGS="--seeds 0 1 2 3 4").
name: tuned_binary_rta_shadow_vf
description: tuned_binary_rta_shadow with the value-function loss clip out of the way (vf_clip_param 1000).
extends: tuned_binary_rta_shadow.yaml

algorithm:
  vf_clip_param: 1000.0
