"""A meshcat server for live JupyterLab previews, bound to 127.0.0.1, that never outlives us.

meshcat's own launcher starts its server in a new session, so a killed kernel leaves
it running. :class:`MeshcatServer` runs the same server through this module's entry
point, which also watches the parent process and exits as soon as it is gone.
``close()`` (or leaving the ``with`` block, or interpreter exit) stops it.

Run by hand: ``python -m breathless_kit.preview.server --parent PID``.
"""
from __future__ import annotations

import atexit
import os
import subprocess
import sys
import threading
import time


class MeshcatServer:
    """meshcat's zmq + web server on 127.0.0.1 in a subprocess; ``zmq_url``, ``web_url``."""

    def __init__(self, timeout: float = 20.0):
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "breathless_kit.preview.server", "--parent", str(os.getpid())],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        atexit.register(self.close)
        urls = {}
        deadline = time.monotonic() + timeout
        while len(urls) < 2:
            line = self.proc.stdout.readline()
            if not line:
                self.close()
                raise RuntimeError("the meshcat server did not start (is meshcat installed? pip install meshcat)")
            key, _, value = line.strip().partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
            if time.monotonic() > deadline:
                self.close()
                raise RuntimeError(f"the meshcat server gave no address within {timeout:g} s")
        self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def close(self) -> None:
        """Stop the server (SIGTERM, then SIGKILL after 3 s); safe to call twice."""
        proc, self.proc = getattr(self, "proc", None), None
        if proc is None:
            return
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(3)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if proc.stdout:
            proc.stdout.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _watch_parent(pid: int, period: float = 0.5) -> None:
    while True:
        time.sleep(period)
        if os.getppid() != pid:
            os._exit(0)


def main(argv=None) -> None:
    import argparse

    parser = argparse.ArgumentParser(description="meshcat server on 127.0.0.1 that exits with its parent")
    parser.add_argument("--parent", type=int, default=None, help="exit when this process is gone")
    args = parser.parse_args(argv)
    if args.parent:
        threading.Thread(target=_watch_parent, args=(args.parent,), daemon=True).start()
    from .offline import import_meshcat

    import_meshcat()
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    bridge = ZMQWebSocketBridge(host="127.0.0.1")
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
