"""``python -m breathless_kit.robot.emulator [--host H] [--log L] [--side-port P]``."""
import sys

from ...cli import main

if __name__ == "__main__":
    sys.exit(main(["emulator", *sys.argv[1:]]))
