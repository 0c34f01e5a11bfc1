# wake_up: the first motion of the day. From a curled, resting pose the arm stirs: tiny
# movements that grow (negative decay) into a full stretch by the end, the shoulder
# lifting, the elbow opening, the wrists rolling as if shaking off sleep.
name: wake_up
description: waking up, small stirrings growing into a stretch
duration: 30
facing: audience
joints:
  shoulder_pan:
    offset: 0
    terms:
      - {amp: 0.02, freq: 0.08, phase: 0, decay: -0.08}
  shoulder_lift:
    offset: -2.0
    terms:
      - {amp: 0.02, freq: 0.1, phase: pi/2, decay: -0.07}
  elbow:
    offset: 2.0
    terms:
      - {amp: 0.02, freq: 0.1, phase: -pi/2, decay: -0.075}
  wrist_1:
    offset: -1.8
    terms:
      - {amp: 0.02, freq: 0.12, phase: 0, decay: -0.08}
  wrist_2:
    offset: -pi/2
    terms:
      - {amp: 0.02, freq: 0.1, phase: pi/2, decay: -0.07}
  wrist_3:
    offset: 0
    terms:
      - {amp: 0.03, freq: 0.15, phase: 0, decay: -0.07}
