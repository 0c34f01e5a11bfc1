"""A meshcat server for live JupyterLab previews, bound to 127.0.0.1, that never outlives us.

meshcat's own launcher starts its server in a new session, so a killed kernel leaves
it running. :class:`MeshcatServer` runs the same server through this module's entry
point, which also watches the parent process and exits as soon as it is gone.
``close()`` (or leaving the ``with`` block, or interpreter exit) stops it.

The browser reaches the server through the Jupyter server, never directly: meshcat's
server stays on 127.0.0.1 and ``jupyter-server-proxy`` forwards
``<jupyter base URL>/proxy/127.0.0.1:<port>/`` to it, HTTP and WebSocket alike, so the
live preview works wherever the notebook does (JupyterHub, an SSH tunnel to the Jupyter
port only, a container). meshcat's own page connects its WebSocket to the host's root,
which a proxied page cannot; the server therefore also serves :data:`VIEWER_PATH`, the
same viewer connecting to the WebSocket *relative* to the page (``../``), which is
meshcat's ``/`` both directly and through the proxy.

Run by hand: ``python -m breathless_kit.preview.server --parent PID``.
"""
from __future__ import annotations

import atexit
import os
import subprocess
import sys
import threading
import time

VIEWER_PATH = "/breathless/"
"""The server's viewer page that finds its WebSocket relative to itself (works proxied)."""

_VIEWER_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>breathless-kit live preview</title>
<style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script src="../static/main.min.js"></script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
// Served through the Jupyter server, this frame shares the notebook page's main thread:
// draw at most FPS frames a second, and while the person works the notebook (a key, a
// click, a drag) hold drawing and scene updates until HOLD ms after their last input,
// so that the notebook's own redraws (the plot a slider changes) come first.
(function () {
  var FPS = __FPS__, HOLD = __HOLD__, last = 0, holdUntil = 0, queue = [];
  var handle = viewer.handle_command_message.bind(viewer);
  function held() { return performance.now() < holdUntil; }
  function hold() { holdUntil = performance.now() + HOLD; }
  try {
    var page = window.parent.document;
    ["keydown", "pointerdown", "pointerup", "wheel"].forEach(function (name) {
      page.addEventListener(name, hold, true);
    });
    page.addEventListener("pointermove", function (e) { if (e.buttons) hold(); }, true);
  } catch (e) {}  // another origin (no proxy): nothing to share
  viewer.handle_command_message = function (message) {
    if (held() || queue.length) queue.push(message); else handle(message);
  };
  viewer.animate = function () {};  // meshcat's own loop draws every frame: replaced below
  function frame(now) {
    requestAnimationFrame(frame);
    if (held()) return;
    while (queue.length) handle(queue.shift());
    if (now - last < 1000 / FPS) return;
    last = now;
    viewer.animator.update();
    if (viewer.needs_render) viewer.render();
  }
  requestAnimationFrame(frame);
})();
var socket = new URL("../", location.href);
socket.protocol = location.protocol === "https:" ? "wss:" : "ws:";
viewer.connect(socket.href);
</script>
</body>
</html>
"""


VIEWER_FPS = 30
"""Frames per second the live viewer draws at most (it shares the notebook page's thread)."""

INPUT_HOLD_MS = 400
"""The live viewer waits this long after the person's last input in the notebook."""


def viewer_page() -> str:
    """The HTML of :data:`VIEWER_PATH`."""
    return _VIEWER_PAGE.replace("__FPS__", str(VIEWER_FPS)).replace("__HOLD__", str(INPUT_HOLD_MS))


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
        self.port = int(self.web_url.rsplit(":", 1)[1].split("/", 1)[0])

    @property
    def viewer_url(self) -> str:
        """The viewer page, direct (``http://127.0.0.1:<port>/breathless/``): for this machine only."""
        return f"http://127.0.0.1:{self.port}{VIEWER_PATH}"

    @property
    def proxy_path(self) -> str:
        """The viewer page below the Jupyter server's base URL, through jupyter-server-proxy."""
        return f"proxy/127.0.0.1:{self.port}{VIEWER_PATH}"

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
    import tornado.web
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class ViewerPage(tornado.web.RequestHandler):
        def get(self):
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.set_header("Cache-Control", "no-store")
            self.write(viewer_page())

    class Bridge(ZMQWebSocketBridge):
        """meshcat's bridge plus :data:`VIEWER_PATH`."""

        def make_app(self):
            app = super().make_app()
            app.add_handlers(r".*", [(VIEWER_PATH, ViewerPage)])
            return app

    bridge = Bridge(host="127.0.0.1")
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
