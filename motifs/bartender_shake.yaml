# bartender_shake: a cocktail shaker held high and shaken hard in short strokes. The
# elbow and wrist_1 shake at one stroke a second, on every other beat, shoulder_lift sways the whole arm
# slowly to the music so the shake travels.
name: bartender_shake
description: shaking a cocktail, quick short strokes
duration: 24
facing: audience
tempo: 120
joints:
  shoulder_pan:
    offset: 0
    terms:
      - {amp: 0.1, beats: 16, phase: 0}
  shoulder_lift:
    offset: -1.8
    terms:
      - {amp: 0.05, beats: 16, phase: pi/2}
  elbow:
    offset: 1.5
    terms:
      - {amp: 0.05, beats: 2, phase: 0}
  wrist_1:
    offset: -1.2
    terms:
      - {amp: 0.06, beats: 2, phase: pi}
  wrist_2:
    offset: -pi/2
  wrist_3:
    offset: 0
