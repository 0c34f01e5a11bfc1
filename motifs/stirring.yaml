# stirring: the arm leans over a big pot of soup in front of it and stirs in slow circles.
# shoulder_lift and the elbow trace the circle in and out, shoulder_pan sweeps it side to
# side a quarter-cycle later; wrist_1 cancels their pitch so the spoon stays upright.
name: stirring
description: circular stirring of a big pot of soup, facing the audience
duration: 32
facing: audience
joints:
  shoulder_pan:
    offset: 0
    terms:
      - {amp: 0.18, freq: 0.25, phase: 0}
  shoulder_lift:
    offset: -1.75
    terms:
      - {amp: 0.10, freq: 0.25, phase: pi/2}
  elbow:
    offset: 1.95
    terms:
      - {amp: 0.10, freq: 0.25, phase: -pi/2}
  wrist_1:
    offset: -1.77
    terms: []
  wrist_2:
    offset: -pi/2
  wrist_3:
    offset: 0
    terms:
      - {amp: 0.15, freq: 0.25, phase: pi}
