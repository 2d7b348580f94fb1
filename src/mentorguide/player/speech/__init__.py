"""Speech engines: the timing model and espeak-ng."""
