# folding_laundry: a shirt shaken out, folded in half and half again. wrist_2 and wrist_3
# turn the cloth over, shoulder_lift and elbow lift and lay it down, shoulder_pan moves
# each folded shirt to the pile beside it every ten seconds.
name: folding_laundry
description: folding laundry, turning and laying down each piece
duration: 40
facing: audience
joints:
  shoulder_pan:
    offset: 0
    terms:
      - {amp: 0.25, freq: 0.05, phase: 0}
  shoulder_lift:
    offset: -1.75
    terms:
      - {amp: 0.1, freq: 0.2, phase: 0}
  elbow:
    offset: 1.9
    terms:
      - {amp: 0.12, freq: 0.2, phase: pi/3}
  wrist_1:
    offset: -1.7
    terms:
      - {amp: 0.15, freq: 0.2, phase: pi}
  wrist_2:
    offset: -pi/2
    terms:
      - {amp: 0.35, freq: 0.1, phase: 0}
  wrist_3:
    offset: 0
    terms:
      - {amp: 0.6, freq: 0.1, phase: pi/2}
