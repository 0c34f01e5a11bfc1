# bartender_pour: pouring a drink. The bottle tips forward over the glass (wrist_1 and
# wrist_3), the pour rocks gently and settles as the glass fills: every term decays,
# so the motion fades towards the held pouring pose.
name: bartender_pour
description: pouring a drink, the motion settling as the glass fills
duration: 30
facing: audience
joints:
  shoulder_pan:
    offset: 0
    terms:
      - {amp: 0.1, freq: 0.1, phase: 0, decay: 0.05}
  shoulder_lift:
    offset: -1.75
    terms:
      - {amp: 0.08, freq: 0.15, phase: 0, decay: 0.06}
  elbow:
    offset: 1.7
    terms:
      - {amp: 0.1, freq: 0.15, phase: pi, decay: 0.06}
  wrist_1:
    offset: -1.6
    terms:
      - {amp: 0.3, freq: 0.1, phase: pi, decay: 0.08}
  wrist_2:
    offset: -pi/2
  wrist_3:
    offset: 0.6
    terms:
      - {amp: 0.6, freq: 0.05, phase: 0, decay: 0.05}
