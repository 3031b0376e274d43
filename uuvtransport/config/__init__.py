"""Scenario files: the frozen, validated schema, TOML in and out, the reference page."""
