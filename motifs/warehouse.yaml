# warehouse: fulfilling orders. An item taken from a low shelf on one side, turned and
# placed into a box on the other, again and again: shoulder_pan turns between shelf and
# box, shoulder_lift and elbow reach down and lift twice per cycle.
name: warehouse
description: fulfilling orders in a warehouse, shelf to box
duration: 48
facing: audience
joints:
  shoulder_pan:
    offset: 0.1
    terms:
      - {amp: 0.5, freq: 0.0625, phase: 0}
  shoulder_lift:
    offset: -1.55
    terms:
      - {amp: 0.18, freq: 0.125, phase: 0}
  elbow:
    offset: 1.85
    terms:
      - {amp: 0.15, freq: 0.125, phase: 0}
  wrist_1:
    offset: -1.9
    terms:
      - {amp: 0.33, freq: 0.125, phase: pi}
  wrist_2:
    offset: -pi/2
  wrist_3:
    offset: 0
    terms:
      - {amp: 0.4, freq: 0.0625, phase: pi}
