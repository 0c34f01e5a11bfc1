# waving: a friendly wave to the audience. The arm is raised, the elbow half open;
# wrist_1 waves the "hand" side to side, the elbow following a little; shoulder_pan turns
# slowly so the wave reaches both sides of the house.
name: waving
description: waving to the audience
duration: 24
facing: audience
joints:
  shoulder_pan:
    offset: 0
    terms:
      - {amp: 0.25, freq: 1/24, phase: pi/2}
  shoulder_lift:
    offset: -1.9
  elbow:
    offset: 1.0
    terms:
      - {amp: 0.06, freq: 0.5, phase: pi/2}
  wrist_1:
    offset: -0.9
    terms:
      - {amp: 0.25, freq: 0.5, phase: 0}
  wrist_2:
    offset: -pi/2
  wrist_3:
    offset: 0
