"""Domain plugins for corl-inspect, built only on the public base classes of `corl_inspect`."""
