# lightbulb: the arm reaches up to a lamp above it and screws in a bulb. shoulder_lift
# and elbow hold the arm high with a small lean into each turn; wrist_3 turns the bulb
# back and forth, a slow breath in wrist_1 keeps the reach alive.
name: lightbulb
description: reaching up to change a lightbulb
duration: 30
facing: audience
joints:
  shoulder_pan:
    offset: 0
  shoulder_lift:
    offset: -1.85
    terms:
      - {amp: 0.05, freq: 0.2, phase: 0}
  elbow:
    offset: 0.9
    terms:
      - {amp: 0.05, freq: 0.2, phase: pi}
  wrist_1:
    offset: -0.6
    terms:
      - {amp: 0.1, freq: 0.1, phase: 0}
  wrist_2:
    offset: -pi/2
  wrist_3:
    offset: 0
    terms:
      - {amp: 0.8, freq: 0.15, phase: 0}
