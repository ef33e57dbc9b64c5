# Issue 16, "time to result": the Blinn-Phong model trained until its in-training evaluation
# first meets the bar (the paper's figures: inspected >= 98.8 %, delta-V <= 13.00 m/s; success
# >= 95 %), each seed stopping there. The recipe is tuned_blinn_phong_rta_penalty's (the RTA
# filter in the loop, -0.1 per N it corrects). `make time-to-result` runs this and its binary
# sibling, then evaluates both.
name: time_to_result_blinn_phong
description: tuned_blinn_phong_rta_penalty, each seed stopped at the first in-training evaluation at the bar, confirmed on 100 episodes.
extends: tuned_blinn_phong_rta_penalty.yaml

training:
  # the bar is tested on 50 evaluation episodes (the same 50 starts each time, seed 1000), not
  # 10: a fixed 10 can be hard for one policy (Blinn-Phong seed 9's ten: a mean of 14.2 m/s after
  # 2 M steps, where its first 50 gave 12.2 and 100 an IQM of 11.7) or easy for another; a bar met is confirmed on 100 more from other
  # starts (seed 1001) before the seed stops, so that a lucky 50 does not end it
  evaluation: {episodes: 50, confirm_episodes: 100}
  stop_when:
    inspected_fraction: {at_least: 0.988}
    delta_v: {at_most: 13.0}         # m/s
    rate_success: {at_least: 0.95}
