"""Frozen-policy evaluation of a run, statistics over seeds, report figures, export."""
