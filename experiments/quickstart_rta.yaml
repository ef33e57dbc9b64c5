# The quickstart preset with the run-time-assurance filter in the loop (issue 10, row b at the
# quickstart's scale): the policy trains on the filtered plant, so it never sees a crash or a
# departure; evaluate it with the filter on (as trained) and off
# (--set env.filters.rta.enabled=false) to see what it learned on its own.
name: quickstart_rta
description: quickstart, with the inspection RTA filter between the thrusters and the simulator.
extends: quickstart.yaml

env:
  filters: !include parts/rta.yaml
