# Example: the binary experiment plus a user reward plugin (plugins/examples/proximity_reward.py).
name: example_proximity_reward
description: inspection_binary with a small bonus for staying 30-150 m from the chief.
extends: inspection_binary.yaml
plugins: [plugins.inspection, plugins.examples.proximity_reward]

env:
  rewards:
    proximity: {plugin: proximity_band, source: position.value, low: 30.0, high: 150.0, weight: 0.0005}
