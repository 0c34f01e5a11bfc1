# bow: the robot bows to the audience. Upright at the start, it leans forward from the
# shoulder, the elbow opening and wrist_1 tucking so the "head" (the tool) looks down,
# holds the bottom of the bow briefly and rises again: one slow cycle per bow, two bows.
name: bow
description: bowing to the audience, twice
duration: 24
facing: audience
joints:
  shoulder_pan:
    offset: 0
  shoulder_lift:
    offset: -1.65
    terms:
      - {amp: 0.3, freq: 1/12, phase: pi}
      - {amp: 0.04, freq: 1/4, phase: 0}
  elbow:
    offset: 1.6
    terms:
      - {amp: 0.2, freq: 1/12, phase: 0}
  wrist_1:
    offset: -1.5
    terms:
      - {amp: 0.25, freq: 1/12, phase: 0}
  wrist_2:
    offset: -pi/2
  wrist_3:
    offset: 0
