# still: standing still, breathing. A near-invisible rise and fall of the shoulder and
# elbow (about six breaths a minute), so the robot looks alive while it waits.
name: still
description: standing still, breathing
duration: 30
facing: audience
joints:
  shoulder_lift:
    offset: -1.9
    terms:
      - {amp: 0.015, freq: 0.1, phase: 0}
  elbow:
    offset: 1.9
    terms:
      - {amp: 0.015, freq: 0.1, phase: pi}
