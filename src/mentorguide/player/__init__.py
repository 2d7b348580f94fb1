"""The scenario player: speech-synchronised cues."""
