# stacking: boxes taken from a pile on one side, lifted, carried across and set down on a
# stack on the other. shoulder_pan carries them across slowly; shoulder_lift and elbow
# dip to pick and to place twice per crossing; wrist_3 turns the box square to the stack.
name: stacking
description: stacking boxes from one pile onto another
duration: 40
facing: audience
joints:
  shoulder_pan:
    offset: 0.15
    terms:
      - {amp: 0.45, freq: 0.1, phase: 0}
  shoulder_lift:
    offset: -1.6
    terms:
      - {amp: 0.15, freq: 0.2, phase: 0}
  elbow:
    offset: 1.9
    terms:
      - {amp: 0.12, freq: 0.2, phase: 0}
  wrist_1:
    offset: -1.85
    terms:
      - {amp: 0.27, freq: 0.2, phase: pi}
  wrist_2:
    offset: -pi/2
  wrist_3:
    offset: 0
    terms:
      - {amp: 0.3, freq: 0.1, phase: 0}
