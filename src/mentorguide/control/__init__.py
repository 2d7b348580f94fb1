"""The multi-agent control system: agent forest, conflict policy, defaults, dispatcher."""
