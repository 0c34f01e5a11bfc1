"""What survives a crash: the show state (saved atomically on every change) and the show log.

:class:`ShowState` holds the cue, the position in the cue, the wall-clock start and
the show clock; :func:`save_state` writes it through the kit's one atomic helper
(:func:`~breathless_kit.core.files.atomic_path`: a fresh random temporary name, 0600, renamed
over the old one), so a process killed at any instant leaves either the old or the new
state, never half of one, and a symlink planted at a fixed ``.tmp`` name is never
followed. :class:`ShowLog` appends one JSON object per line (cue start/end, fault,
recovery, operator command), flushed at once, to a 0600 file opened without following
symlinks. The state folder itself is made 0700 (:func:`~breathless_kit.core.files.private_folder`).
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from enum import StrEnum
from pathlib import Path

from ..core.errors import UserError


class Phase(StrEnum):
    """Where the runner is (saved as its string value, read back as a Phase).

    The runner's state machine (:data:`~breathless_kit.show.runner.TRANSITIONS`,
    :meth:`~breathless_kit.show.runner.Runner._to`) lives in the runner; the phases live here,
    beside the state that carries one, so the state file and its readers need no runner."""

    READY = "ready"        # loaded, nothing played yet
    WAITING = "waiting"    # at rest, waiting for GO (start of a manual show, end of an open-ended cue)
    ENTRY = "entry"        # the safe transition to where the cue continues
    BODY = "body"          # the cue's body plays
    HELD = "held"          # the operator held: at rest, waiting for GO
    BLOCKED = "blocked"    # no safe way to the cue from where the arm was left: waiting for GO
    FAULT = "fault"        # a robot fault: recovering
    DONE = "done"          # the show ended
    STOPPED = "stopped"    # the operator stopped the show (or it could not recover)


@dataclass
class ShowState:
    """The runner's state.

    cue : index of the current cue; position : seconds into its body (s);
    phase : the runner's :class:`Phase` (in the file: its string value, "ready" | "waiting" |
        "entry" | "body" | "held" | "blocked" | "fault" | "done" | "stopped"); only the runner's
        ``_to()`` changes it;
    wall_start : Unix time the show started; show_time : show seconds played so far;
    robot_q : the arm's last measured pose (6 floats, rad) or None;
    sheet_digest : which sheet this belongs to; runs : how often the runner (re)started;
    extra : anything else (faults done, teach recordings, …).
    """

    cue: int = 0
    position: float = 0.0
    phase: Phase = Phase.READY
    wall_start: float | None = None
    show_time: float = 0.0
    robot_q: list | None = None
    sheet_digest: str = ""
    runs: int = 0
    updated: float = 0.0
    extra: dict = field(default_factory=dict)


def save_state(path, state: ShowState, durable: bool = True) -> None:
    """Write ``state`` atomically (temp file + rename; ``durable`` also fsyncs for power loss)."""
    from ..core.files import PRIVATE, atomic_write_text

    path = Path(path)
    state.updated = time.time()
    if path not in _TIDIED:      # a writer killed mid-save left its temporary file: the next process removes it
        _TIDIED.add(path)
        for stale in path.parent.glob(f".{path.name}.*.tmp"):
            try:
                stale.unlink()   # a symlink is removed, never followed
            except OSError:
                pass
    atomic_write_text(path, json.dumps(asdict(state)), mode=PRIVATE, durable=durable)


_TIDIED: set = set()


def load_state(path) -> ShowState | None:
    """The saved state, or None when there is none yet."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return ShowState(**dict(data, phase=Phase(data.get("phase", Phase.READY))))
    except (ValueError, TypeError, AttributeError) as e:
        raise UserError(f"{path}: not a show state file ({e}); delete it to start the show from the top") from None


class ShowLog:
    """JSON-lines log: ``log.write("cue_start", cue=3, ...)`` appends ``{"t_wall", "event", ...}``."""

    def __init__(self, path=None):
        self.path = Path(path) if path else None
        if self.path:
            from ..core.files import open_private_log

            self._f = open_private_log(self.path)
        else:
            self._f = None
        self.events: list = []

    def write(self, event: str, **fields) -> dict:
        entry = {"t_wall": round(time.time(), 6), "event": event, **fields}
        self.events.append(entry)
        if self._f:
            self._f.write(json.dumps(entry, default=_plain) + "\n")
            self._f.flush()
        return entry

    def close(self):
        if self._f:
            self._f.close()
            self._f = None


def _plain(x):
    if hasattr(x, "tolist"):
        return x.tolist()
    return str(x)


def read_log(path) -> list:
    """Every entry of a JSON-lines show log (a torn last line from a killed process is skipped)."""
    out = []
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        try:
            out.append(json.loads(line))
        except ValueError:
            continue
    return out


def pending_faults(events) -> tuple[list, list]:
    """``(kinds, fault_ids)`` of the faults in show-log ``events`` not yet answered by ``recovered``.

    A ``show_end`` closes the account. ``fault_ids`` are the injected faults' indices (rehearsal).
    """
    kinds, ids = [], []
    for e in events:
        if e.get("event") == "show_end":
            kinds = []
        elif e.get("event") == "fault":
            kinds.append(e.get("kind"))
            if e.get("fault_id") is not None:
                ids.append(e["fault_id"])
        elif e.get("event") == "recovered" and e.get("kind") in kinds:
            kinds.remove(e["kind"])
    return kinds, ids
