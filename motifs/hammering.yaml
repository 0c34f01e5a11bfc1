# hammering: nails driven into a board in front of the arm. Each blow is a strong, quick
# downward swing followed by a slower lift: the elbow and wrist_1 follow a sawtooth built
# from three harmonics (sin x - sin 2x / 2.5 + sin 3x / 5 shape), shoulder_lift adds weight.
name: hammering
description: hammering nails, a quick strong blow and a slower lift
duration: 30
facing: audience
tempo: 42
joints:
  shoulder_pan:
    offset: -0.1
  shoulder_lift:
    offset: -1.7
    terms:
      - {amp: 0.08, beats: 2, phase: -pi/2}
  elbow:
    offset: 1.8
    terms:
      - {amp: 0.2, beats: 2, phase: -pi/2}
      - {amp: 0.05, beats: 1, phase: pi/2}
      - {amp: 0.02, beats: 2/3, phase: -pi/2}
  wrist_1:
    offset: -1.7
    terms:
      - {amp: 0.15, beats: 2, phase: -pi/2}
      - {amp: 0.04, beats: 1, phase: pi/2}
  wrist_2:
    offset: -pi/2
  wrist_3:
    offset: 0
