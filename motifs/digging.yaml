# digging: a spade pushed down and forward into the ground, levered up, and the earth
# tossed to the side. shoulder_lift and elbow drive the dig (elbow a little behind the
# shoulder), shoulder_pan throws to stage left at the top of each stroke.
name: digging
description: digging a hole with a spade, tossing the earth over the shoulder
duration: 30
facing: audience
joints:
  shoulder_pan:
    offset: 0.1
    terms:
      - {amp: 0.2, freq: 0.2, phase: pi/2}
  shoulder_lift:
    offset: -1.55
    terms:
      - {amp: 0.22, freq: 0.2, phase: 0}
  elbow:
    offset: 1.75
    terms:
      - {amp: 0.25, freq: 0.2, phase: pi/4}
  wrist_1:
    offset: -1.9
    terms:
      - {amp: 0.3, freq: 0.2, phase: pi}
  wrist_2:
    offset: -pi/2
  wrist_3:
    offset: 0
