# wall_painting: a roller on an imaginary wall in front of the robot. shoulder_lift and the
# elbow move together so the roller runs up and down the wall; wrist_1 cancels their pitch
# so the roller stays flat; shoulder_pan shifts slowly along the wall stroke by stroke.
name: wall_painting
description: painting a wall with a roller, long vertical strokes
duration: 40
facing: audience
joints:
  shoulder_pan:
    offset: 0
    terms:
      - {amp: 0.3, freq: 0.05, phase: pi/2}
  shoulder_lift:
    offset: -1.6
    terms:
      - {amp: 0.25, freq: 0.2, phase: 0}
  elbow:
    offset: 1.4
    terms:
      - {amp: 0.3, freq: 0.2, phase: 0}
  wrist_1:
    offset: -1.35
    terms:
      - {amp: 0.55, freq: 0.2, phase: pi}
  wrist_2:
    offset: -pi/2
  wrist_3:
    offset: 0
