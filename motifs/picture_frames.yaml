# picture_frames: hanging pictures on a wall and setting them straight. shoulder_pan steps
# along the wall from frame to frame, wrist_2 tilts each frame left and right until it is
# level, shoulder_lift and elbow raise and lower it onto the hook.
name: picture_frames
description: hanging picture frames and levelling them
duration: 40
facing: audience
joints:
  shoulder_pan:
    offset: 0
    terms:
      - {amp: 0.35, freq: 0.04, phase: 0}
  shoulder_lift:
    offset: -1.7
    terms:
      - {amp: 0.08, freq: 0.08, phase: 0}
  elbow:
    offset: 1.5
    terms:
      - {amp: 0.1, freq: 0.08, phase: pi}
  wrist_1:
    offset: -1.4
  wrist_2:
    offset: -pi/2
    terms:
      - {amp: 0.15, freq: 0.16, phase: 0}
      - {amp: 0.05, freq: 0.32, phase: pi/2}
  wrist_3:
    offset: 0
