# Issue 10's aim, a margin for braking too late: the policies trained in shadow mode crash alone
# by flying in and braking too late (docs/results.md, "Safety"). This is tuned_binary_rta_shadow
# trained against a crash radius of 20 m instead of 15 m (the crash done's buffer 10 m, so the
# filter's radius follows it), and evaluated against the paper's 15 m
# (`--set env.dones.crash.buffer=5.0`): a policy that would brake too late for the wider sphere
# still has 5 m to stop. `make safety-margin-tuned_binary_rta_shadow_margin` trains it into
# runs/row_shadow and evaluates it alone and guarded, both at 15 m.
name: tuned_binary_rta_shadow_margin
description: tuned_binary_rta_shadow trained against a 20 m crash radius, evaluated against 15 m.
extends: tuned_binary_rta_shadow.yaml

env:
  dones:
    crash: {buffer: 10.0}    # |p| < r_c + 10 m ends a training episode; evaluated at 5 m
