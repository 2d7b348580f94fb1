"""Scenario generation: two-stage LLM pipeline, offline generator, scenario store."""
