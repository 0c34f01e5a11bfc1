"""The dancer's cue display: a local web page in very large type, and a lighting view.

:class:`CueDisplay` serves, from a thread (stdlib ``http.server``):

- ``/`` — current cue and its notes, next cue, countdown (ids ``current-cue``,
  ``current-notes``, ``next-cue``, ``countdown``), updated live by polling ``/state``
  with ``fetch`` — no reload; between polls the countdown ticks on in the page itself;
- ``/lighting`` — the Lighting column of the current and next cue (ids
  ``current-lighting``, ``next-lighting``);
- ``/state`` — the runner's :meth:`~breathless_kit.show.runner.Runner.status` as JSON.

It binds 127.0.0.1 unless given a LAN address (``--display-host``); port 0 picks a
free port (see :attr:`CueDisplay.url`).
"""
from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from ..errors import UserError

POLL_MS = 250
TICK_MS = 100
"""The countdown is redrawn this often (ms) from the last /state and the page's own clock."""

_STYLE = """
body { background:#000; color:#fff; font-family: system-ui, sans-serif; margin:0; padding:2vh 3vw; }
.label { font-size:3vh; color:#888; text-transform:uppercase; letter-spacing:.2em; margin-top:2vh; }
#current-cue, #current-lighting { font-size:14vh; font-weight:700; line-height:1.05; }
#current-notes { font-size:6vh; color:#ffd75e; }
#next-cue, #next-lighting { font-size:8vh; color:#9fd3ff; }
#countdown { font-size:18vh; font-variant-numeric:tabular-nums; font-weight:700; }
#phase { font-size:3vh; color:#f66; }
"""

_SCRIPT = """
let last = null, lastAt = 0;
function mmss(sec) {
  const s = Math.ceil(Math.max(0, sec)), h = Math.floor(s / 3600), m = Math.floor(s %% 3600 / 60), r = s %% 60;
  const two = x => String(x).padStart(2, '0');
  return h ? h + ':' + two(m) + ':' + two(r) : m + ':' + two(r);
}
function show(s) {
  const cue = c => c ? (c.number + '  ' + c.label) : '—';
  const view = render(s, cue);
  // between polls the countdown ticks on here, smoothly, while the cue body runs
  if (s.phase === 'body' && view['countdown'] === s.countdown)
    view['countdown'] = mmss(s.countdown_s - (performance.now() - lastAt) / 1000);
  for (const [id, text] of Object.entries(view)) {
    const el = document.getElementById(id);
    if (el && el.textContent !== text) el.textContent = text;
  }
}
async function poll() {
  try {
    const s = await (await fetch('/state', {cache: 'no-store'})).json();
    last = s; lastAt = performance.now();
    show(s);
  } catch (e) { document.getElementById('phase').textContent = 'reconnecting…'; }
  setTimeout(poll, %(poll)d);
}
setInterval(() => { if (last) show(last); }, %(tick)d);
poll();
"""

_MAIN_RENDER = """
function render(s, cue) {
  return {'current-cue': cue(s.current), 'current-notes': s.current ? s.current.notes : '',
          'next-cue': cue(s.next), 'countdown': s.open_ended && s.phase === 'waiting' ? 'GO' : s.countdown,
          'phase': s.phase === 'body' || s.phase === 'entry' ? '' : s.phase};
}
"""

_LIGHT_RENDER = """
function render(s, cue) {
  return {'current-cue': cue(s.current), 'current-lighting': s.current ? s.current.lighting : '',
          'next-cue': cue(s.next), 'next-lighting': s.next ? s.next.lighting : '', 'countdown': s.countdown,
          'phase': s.phase};
}
"""


def page(status: dict, view: str = "dancer") -> str:
    """The HTML page, pre-filled with ``status`` (so it reads right before the first poll)."""
    from html import escape

    cur, nxt = status.get("current"), status.get("next")
    name = (lambda c: escape(f"{c['number']}  {c['label']}") if c else "—")
    if view == "lighting":
        body = (f'<div class="label">now</div><div id="current-cue">{name(cur)}</div>'
                f'<div id="current-lighting">{escape(cur["lighting"]) if cur else ""}</div>'
                f'<div class="label">next</div><div id="next-cue">{name(nxt)}</div>'
                f'<div id="next-lighting">{escape(nxt["lighting"]) if nxt else ""}</div>'
                f'<div class="label">in</div><div id="countdown">{escape(status.get("countdown", ""))}</div>')
        render = _LIGHT_RENDER
    else:
        body = (f'<div class="label">now</div><div id="current-cue">{name(cur)}</div>'
                f'<div id="current-notes">{escape(cur["notes"]) if cur else ""}</div>'
                f'<div class="label">next</div><div id="next-cue">{name(nxt)}</div>'
                f'<div class="label">time left</div><div id="countdown">{escape(status.get("countdown", ""))}</div>')
        render = _MAIN_RENDER
    return (f'<!doctype html><html><head><meta charset="utf-8"><title>breathless cue display</title>'
            f'<meta name="viewport" content="width=device-width, initial-scale=1"><style>{_STYLE}</style></head>'
            f'<body>{body}<div id="phase"></div><script>{render}{_SCRIPT % {"poll": POLL_MS, "tick": TICK_MS}}</script>'
            f'</body></html>')


class CueDisplay:
    """Serve the display for ``status`` (a zero-argument callable returning the status dict)."""

    def __init__(self, status, host: str = "127.0.0.1", port: int = 0):
        self.status = status
        display = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self):  # noqa: N802 - http.server's name
                path = self.path.split("?")[0]
                if path == "/state":
                    body, kind = json.dumps(display.status()).encode(), "application/json"
                elif path in ("/", "/index.html"):
                    body, kind = page(display.status()).encode(), "text/html; charset=utf-8"
                elif path == "/lighting":
                    body, kind = page(display.status(), "lighting").encode(), "text/html; charset=utf-8"
                else:
                    self.send_error(404, "try / (dancer), /lighting or /state")
                    return
                self.send_response(200)
                self.send_header("Content-Type", kind)
                self.send_header("Cache-Control", "no-store")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args):
                pass

        ThreadingHTTPServer.allow_reuse_address = True
        try:
            self.server = ThreadingHTTPServer((host, int(port)), Handler)
        except (OSError, OverflowError) as e:
            raise UserError(f"cue display on {host}:{port}: cannot listen there ({e}); give another --display "
                            "PORT (0 picks a free one) or an address of this machine for --display-host") from None
        self.server.daemon_threads = True
        self.thread = threading.Thread(target=self.server.serve_forever, name="cue-display", daemon=True)

    @property
    def url(self) -> str:
        host, port = self.server.server_address[:2]
        return f"http://{host}:{port}/"

    def start(self) -> "CueDisplay":
        self.thread.start()
        return self

    def close(self):
        self.server.shutdown()
        self.server.server_close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.close()
