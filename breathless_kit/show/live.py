"""The live-show notebook's API: one object, one call per cue, and a runner widget.

::

    show = open_show("../media/show/short", robot="sim")   # robot="ur:192.168.1.10" on stage
    show.summary()
    show.widget()        # GO, hold, skip, current and next cue, countdown
    show.cue(1)          # one cell per cue: plays it (cues numbered from 1, like the display)

The widget's logic is :meth:`LiveShow.press` (a pure callback the tests call); the
binder :meth:`LiveShow.widget` only wires buttons to it and returns at once in CI.
"""
from __future__ import annotations

import threading
from pathlib import Path

from ..ci import running_in_ci


class LiveShow:
    """A compiled show, a robot and a runner, driven cue by cue."""

    def __init__(self, sheet, robot="sim", state=None, log=None, display=None, osc=None, profile="stage",
                 audio=True):
        from ..robot import connect, parse_robot
        from .audio import Player
        from .compile import compile_show
        from .display import CueDisplay
        from .lighting import Lighting
        from ..robot.sim import SimDancer
        from .runner import Runner

        kind, _ = parse_robot(robot)
        self.show = compile_show(sheet, profile=profile)
        name = Path(sheet).stem.replace(" ", "_") or "show"
        self._scratch = None   # a temporary folder of ours, removed by close()
        if state is None:  # under CI a fresh folder each run; on stage a fixed one, so a crash resumes
            import tempfile

            if running_in_ci():
                folder = self._scratch = Path(tempfile.mkdtemp(prefix="breathless-live-"))
            else:
                folder = Path("out") / "live" / name
            state = folder / "state.json"
        state = Path(state)
        state.parent.mkdir(parents=True, exist_ok=True)
        options = {"realtime": not running_in_ci(), "dancer": SimDancer()} if kind == "sim" else {}
        self.runner = Runner(self.show, lambda: connect(robot, profile=profile, **options), state,
                             log or state.with_name("show.jsonl"), auto=True, audio=Player(enabled=audio),
                             lighting=Lighting(osc), profile=profile, durable=kind != "sim")
        self.display = CueDisplay(self.runner.status, port=display).start() if display is not None else None
        self._thread = None
        self._closed = False

    # -- cells ----------------------------------------------------------------------
    def summary(self) -> dict:
        """Cues, total time, breaks (and the lint's warnings)."""
        out = self.show.summary()
        out["warnings"] = [f.hint for f in self.show.findings if f.severity == "warning"]
        return out

    def cue(self, number: int) -> dict:
        """Play cue ``number`` (from 1) and return the status after it."""
        if not 1 <= number <= len(self.show.plans):
            raise ValueError(f"cue {number}: this show has cues 1–{len(self.show.plans)}")
        self.runner.play_cue(number - 1)
        return self.status()

    def status(self) -> dict:
        return self.runner.status()

    # -- the runner widget ------------------------------------------------------------
    def press(self, action: str, arg=None) -> dict:
        """The widget's callback: ``go`` (play the current cue in the background), ``hold``, ``skip``
        (``arg`` cues, default 1), ``stop``. Returns the status."""
        busy = self._thread is not None and self._thread.is_alive()
        if action == "go":
            if busy:
                self.runner.command("go")
            else:
                k = self.runner.state.cue
                self._thread = threading.Thread(target=self.runner.play_cue, args=(k,), daemon=True)
                self._thread.start()
        elif action in ("hold", "stop"):
            if busy:
                self.runner.command(action)
        elif action == "skip":
            if busy:
                self.runner.command("skip", arg or 1)
            else:
                n = len(self.show.plans)
                self.runner.state.cue = max(0, min(n - 1, self.runner.state.cue + int(arg or 1)))
        else:
            raise ValueError(f"unknown action {action!r}; use go, hold, skip or stop")
        return self.status()

    def widget(self):
        """GO / hold / skip buttons and the current cue, next cue and countdown (ipywidgets)."""
        import ipywidgets as w

        label = w.HTML()

        def refresh(status=None):
            s = status or self.status()
            cur, nxt = s["current"], s["next"]
            label.value = (f"<div style='font-size:1.6em'><b>{cur['number']} {cur['label']}</b> "
                           f"[{s['phase']}] {s['countdown']}</div>" if cur else "<b>end of show</b>") + \
                          (f"<div>next: {nxt['number']} {nxt['label']}</div>" if nxt else "")

        buttons = []
        for action in ("go", "hold", "skip", "stop"):
            b = w.Button(description=action.upper())
            b.on_click(lambda _b, a=action: refresh(self.press(a)))
            buttons.append(b)
        refresh()
        box = w.VBox([w.HBox(buttons), label])
        if running_in_ci():
            return box
        def tick():  # keep the countdown moving until the show ends or stops
            import time
            while not self._closed and self.status()["phase"] not in ("done", "stopped"):
                time.sleep(0.5)
                refresh()
            refresh()
        threading.Thread(target=tick, daemon=True).start()
        return box

    def close(self):
        self._closed = True
        if self.display:
            self.display.close()
        self.runner.log.close()
        self.runner.audio.close()
        if self.runner.robot is not None:
            self.runner.robot.close()
        if self._scratch is not None:
            import shutil

            shutil.rmtree(self._scratch, ignore_errors=True)


def open_show(sheet, robot="sim", **options) -> LiveShow:
    """The live show for ``sheet`` on ``robot`` ("sim" or "ur:HOST"); see :class:`LiveShow`."""
    return LiveShow(sheet, robot=robot, **options)
