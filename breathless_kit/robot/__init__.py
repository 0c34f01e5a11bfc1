"""The robot layer: simulated UR5e, the ur_rtde driver, the controller emulator."""
