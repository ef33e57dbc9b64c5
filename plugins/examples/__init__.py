"""Worked examples of user plugins (see docs/plugins.md)."""
