"""The emulator's JSON-lines event log: one object per line, written in batches.

Each event has ``ts`` (wall-clock seconds), ``t`` (controller time, s), ``kind``
(command, dashboard, script, rtde, connection, fault, inject, malformed,
emulator), ``name`` and ``args``; commands also carry ``id`` (the command
register value), ``seq`` (per command name, from 1) and ``session``.
"""
from __future__ import annotations

import contextlib
import json
import queue
import threading
import time


class EventLog:
    """JSON-lines event log written by a background thread every 0.05 s; :meth:`flush`
    waits for the next write (no path: events are only counted by the server)."""

    FLUSH_EVERY = 0.05

    def __init__(self, path=None, clock=lambda: 0.0):
        self.path, self.clock = path, clock
        self.queue: queue.Queue = queue.Queue()
        self.file = open(path, "a", buffering=1 << 16) if path else None
        self.thread = threading.Thread(target=self._write, name="emulator-log", daemon=True)
        self.thread.start()

    def emit(self, event: dict):
        event = {"ts": round(time.time(), 6), "t": round(self.clock(), 6), **event}
        self.queue.put(event)

    def flush(self, timeout: float = 2.0) -> bool:
        """Write out everything emitted so far; True once it is on disk."""
        done = threading.Event()
        self.queue.put(done)
        return done.wait(timeout)

    def _write(self):
        # drain in batches: one wake-up per FLUSH_EVERY, not one per event
        while True:
            time.sleep(self.FLUSH_EVERY)
            batch = []
            with contextlib.suppress(queue.Empty):
                while True:
                    batch.append(self.queue.get_nowait())
            lines, waiting, stop = [], [], False
            for event in batch:
                if event is None:
                    stop = True
                elif isinstance(event, threading.Event):
                    waiting.append(event)
                else:
                    lines.append(json.dumps(event, separators=(",", ":")))
            if self.file and lines:
                self.file.write("\n".join(lines) + "\n")
                self.file.flush()
            for event in waiting:
                event.set()
            if stop:
                return

    def close(self):
        self.queue.put(None)
        self.thread.join(timeout=5)
        if self.file:
            self.file.close()
