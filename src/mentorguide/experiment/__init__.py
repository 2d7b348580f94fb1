"""The paper's experiment: baseline system, metrics, runner, timeline picture."""
