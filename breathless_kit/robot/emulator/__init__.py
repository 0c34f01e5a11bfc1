"""A UR e-Series controller emulator that the unmodified ur_rtde client talks to."""
