"""The show: cue sheets, the runner, the dancer cue display, music and lighting."""
