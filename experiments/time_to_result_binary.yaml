# Issue 16, "time to result": the binary model trained until its in-training evaluation first
# meets the bar (the paper's figures: inspected >= 99.8 %, delta-V <= 14.46 m/s; success >= 95 %),
# each seed stopping there. The recipe is tuned_binary_rta_penalty's (the RTA filter in the loop,
# -0.1 per N it corrects), the one whose seeds all reached the bar (docs/performance.md, "Time to
# result"). `make time-to-result` runs this and its Blinn-Phong sibling, then evaluates both.
name: time_to_result_binary
description: tuned_binary_rta_penalty, each seed stopped at the first in-training evaluation at the bar, confirmed on 100 episodes.
extends: tuned_binary_rta_penalty.yaml

training:
  # the bar is tested on 50 evaluation episodes (the same 50 starts each time, seed 1000), not
  # 10: a fixed 10 can be hard for one policy (Blinn-Phong seed 9's ten: a mean of 14.2 m/s after
  # 2 M steps, where its first 50 gave 12.2 and 100 an IQM of 11.7) or easy for another; a bar met is confirmed on 100 more from other
  # starts (seed 1001) before the seed stops, so that a lucky 50 does not end it
  evaluation: {episodes: 50, confirm_episodes: 100}
  stop_when:
    inspected_fraction: {at_least: 0.998}
    delta_v: {at_most: 14.46}        # m/s
    rate_success: {at_least: 0.95}
