# mopping: long, low figure-eights across the floor in front of the stand. shoulder_pan
# sweeps wide and slow; shoulder_lift and elbow push the mop out and pull it back twice per
# sweep (the figure eight); wrist_1 keeps the handle at a steady angle.
name: mopping
description: mopping the floor in wide figure-eights
duration: 40
facing: audience
joints:
  shoulder_pan:
    offset: 0.1
    terms:
      - {amp: 0.4, freq: 0.125, phase: 0}
  shoulder_lift:
    offset: -1.4
    terms:
      - {amp: 0.1, freq: 0.25, phase: 0}
  elbow:
    offset: 1.75
    terms:
      - {amp: 0.1, freq: 0.25, phase: pi}
  wrist_1:
    offset: -1.9
  wrist_2:
    offset: -pi/2
    terms:
      - {amp: 0.1, freq: 0.125, phase: pi/2}
  wrist_3:
    offset: 0
