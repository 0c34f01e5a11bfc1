"""The show: cue sheets, the runner, the dancer cue display, music and lighting.

- :mod:`.sheet` — read a cue sheet (``.xlsx`` or Google-Sheets CSV exports) into cues;
- :mod:`.compile` — the whole show as one 500 Hz timeline, the strict lint, show-level checks;
- :mod:`.runner` / :mod:`.sections` — GO, hold, skip, goto, stop; crash-proof resume;
- :mod:`.state` — the atomic state file and the JSON-lines show log;
- :mod:`.display`, :mod:`.audio`, :mod:`.lighting` — cue display, music, OSC;
- :mod:`.console` (``breathless show``), :mod:`.rehearse` (``breathless rehearse``),
  :mod:`.live` and :mod:`.notebook` (``breathless notebook``, the live-show notebook);
- :mod:`.samples` — the sample shows in ``media/show/``.
"""
