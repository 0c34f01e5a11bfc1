"""The dancer's cue display: a local web page in very large type, and a lighting view.

:class:`CueDisplay` serves, from a thread (stdlib ``http.server``):

- ``/`` — current cue and its notes, next cue, countdown (ids ``current-cue``,
  ``current-notes``, ``next-cue``, ``countdown``), updated live by polling ``/state`` — no
  reload; between polls the countdown ticks on in the page itself (never backwards);
- ``/lighting`` — the Lighting column of the current and next cue (ids
  ``current-lighting``, ``next-lighting``);
- ``/state`` — the runner's :meth:`~breathless_kit.show.runner.Runner.status` as JSON;
  ``/events`` — the same, pushed (server-sent events) whenever it changes: the pages
  listen to it (polling ``/state`` only where that fails), so HOLD shows at once.

Given a ``command`` callback (the live-show notebook's :meth:`~.live.LiveShow.press`) it
is also the show's control server, answering whatever the notebook kernel does:

- ``/control`` — the operator's panel: GO / HOLD / SKIP / BACK / STOP, current and next
  cue, countdown; ``/line?cue=N`` — one cue cell's live line;
- ``/ws`` — the panel's WebSocket: the status pushed to it, its buttons' commands
  (``{"name": "hold", "arg": null}``) sent back on the same connection, so a HOLD needs
  no new descriptor; ``POST /command`` takes the same JSON (the fallback). Both are
  authorised by the session cookie and refuse another site's ``Origin``.

No secret is ever written into a page's URL (so none reaches a notebook file, a text repr
or a log): a page is opened with a one-time ``ticket`` (:meth:`CueDisplay.ticket`) that the
server exchanges for an ``HttpOnly; SameSite=Strict`` cookie holding the session secret,
and then forgets (a saved notebook's iframe, opened again, says to run the cell again).
Programs in the show's own process may send the secret in ``X-Breathless-Token``. Every
request's ``Host`` must be one of the server's names (127.0.0.1, localhost, ::1, the
``--display-host``, ``$BREATHLESS_ALLOWED_HOSTS``, and the name under which a page brought
a valid ticket — the Jupyter server's, through its proxy; a DNS-rebinding page is refused),
and a POST's ``Origin``, when sent, must be one too or the request's own host.

Every page fetches relative URLs, so it works behind jupyter-server-proxy at
``<base>/proxy/PORT/`` (see :meth:`CueDisplay.browser_url`). It binds 127.0.0.1 unless
given a LAN address (``--display-host``); port 0 picks a free port (see
:attr:`CueDisplay.url`). The server is bounded (see :class:`CueDisplay`).
"""
from __future__ import annotations

import importlib.util
import io
import json
import os
import queue
import secrets
import socket
import threading
import time
from urllib.parse import urlencode

from ..core.errors import UserError

POLL_MS = 250
WORKERS = 4
"""Worker threads answering requests (fixed: a crowd of connections never makes more)."""
MAX_CONNECTIONS = 64
"""Open connections at most (in the waiting room, answered and streams); the oldest in the room makes room."""
BACKLOG = 4096
"""Connections the kernel holds, handshake done, until the server takes them (no descriptor of ours;
the system's ``net.core.somaxconn`` caps it). Deep enough for a crowd: a client's request waits there
and is answered the moment it is taken, however fast the crowd reconnects."""
MAX_STREAMS = 16
"""Streams at most (``/ws`` panels, ``/events`` listeners): they never use up the room of the rest."""
READ_TIMEOUT_S = 2.0
"""A connection has this long to send its whole request (from when it reaches the server), and a
worker this long for each write of the answer."""
MAX_HEAD = 16384
"""A request's head (line and headers) at most (bytes); a longer one is answered 431 and closed."""
MAX_BODY = 4096
"""A request's body at most (bytes): a command is a few bytes of JSON."""
MAX_REQUEST = MAX_HEAD + MAX_BODY
PUSH_S = 0.05
"""The push thread looks at the status this often (s), and at once after a command."""
KEEPALIVE_S = 10.0
TICKET_S = 30.0
"""A panel's one-time ticket is good for this long (s) before it is used."""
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
let last = null, lastAt = 0, shown = null;
function mmss(sec) {
  const s = Math.ceil(Math.max(0, sec)), h = Math.floor(s / 3600), m = Math.floor(s %% 3600 / 60), r = s %% 60;
  const two = x => String(x).padStart(2, '0');
  return h ? h + ':' + two(m) + ':' + two(r) : m + ':' + two(r);
}
function show(s) {
  const cue = c => c ? (c.number + '  ' + c.label) : '—';
  const view = render(s, cue);
  // between updates the countdown ticks on here while the cue body runs, and never runs backwards:
  // a later status that says more time is left than the page already showed (the same cue) does not win
  if (s.phase === 'body' && view['countdown'] === s.countdown) {
    const key = (s.current && s.current.number) + '/' + s.cue;
    let left = s.countdown_s - (performance.now() - lastAt) / 1000;
    if (shown && shown.key === key) left = Math.min(left, shown.left);
    shown = {key: key, left: left};
    view['countdown'] = mmss(left);
  } else shown = null;
  for (const [id, text] of Object.entries(view)) {
    const el = document.getElementById(id);
    if (el && el.textContent !== text) el.textContent = text;
  }
}
function take(s) { last = s; lastAt = performance.now(); show(s); }
function lost() { document.getElementById('phase').textContent = %(lost)s; }
async function poll() {
  try { take(await (await fetch('state', {cache: 'no-store'})).json()); } catch (e) { lost(); }
  setTimeout(poll, %(poll)d);
}
// the status is pushed (server-sent events, through the same path as the page); polled if that fails
function listen() {
  if (!window.EventSource) return poll();
  const es = new EventSource('events');
  let opened = false;
  es.onopen = () => { opened = true; };
  es.onmessage = m => take(JSON.parse(m.data));
  es.onerror = () => { if (!opened) { es.close(); poll(); } else lost(); };
}
setInterval(() => { if (last) show(last); }, %(tick)d);
%(start)s();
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
            f'<body>{body}<div id="phase"></div><script>{render}{_script()}</script></body></html>')


def _script(lost: str = "reconnecting…", poll: int = POLL_MS, push="poll") -> str:
    """The pages' script, started by ``push``: ``"panelConnect"`` (the panel's WebSocket, see
    ``_PANEL_SCRIPT``), ``"listen"`` (``/events``, server-sent events) or ``"poll"`` (``/state``: the
    cue lines, the dancer's and the lighting display). Each falls back to the next when its way is
    closed (a proxy without WebSockets)."""
    return _SCRIPT % {"poll": poll, "tick": TICK_MS, "lost": json.dumps(lost), "start": push}


_PANEL_STYLE = """
body { font-family: system-ui, sans-serif; margin: 0; padding: 4px 6px; color: #222; }
button { font-size: 1.25em; font-weight: 700; min-width: 6em; margin: 0 .4em .4em 0; padding: .35em .6em;
         border: 1px solid #888; border-radius: 4px; background: #f4f4f4; cursor: pointer; }
#go { background: #2e7d32; color: #fff; } #hold { background: #ef8f00; color: #fff; }
#stop { background: #c62828; color: #fff; }
#current-cue { font-size: 1.5em; font-weight: 700; } #phase { color: #c62828; font-weight: 700; }
#countdown { font-size: 1.5em; font-variant-numeric: tabular-nums; margin-left: .5em; }
#next-cue, #said { color: #555; } #line { font-size: 1.05em; } .links { font-size: .85em; }
"""

_PANEL_SCRIPT = """
// the panel's own connection (a WebSocket through the same path as the page): the status comes in
// on it and the buttons go out on it — a HOLD needs no new connection; POST /command if it is down
let ws = null;
function said(s) { document.getElementById('said').textContent = s.said || s.error || ''; }
function panelConnect() {
  if (!window.WebSocket) return listen();
  const u = new URL('ws', location.href);
  u.protocol = u.protocol === 'https:' ? 'wss:' : 'ws:';
  let opened = false;
  const sock = new WebSocket(u.href);
  sock.onopen = () => { opened = true; ws = sock; };
  sock.onmessage = m => { const s = JSON.parse(m.data);
    if (s.said !== undefined || s.error !== undefined) said(s);
    if (s.state) take(s.state); };
  sock.onclose = () => { ws = null; if (opened) { lost(); setTimeout(panelConnect, 500); } else listen(); };
}
async function send(name, arg) {
  const msg = JSON.stringify({name: name, arg: arg === undefined ? null : arg});
  if (ws && ws.readyState === 1) { ws.send(msg); return; }
  try {
    const r = await fetch('command', {method: 'POST', cache: 'no-store', credentials: 'same-origin',
      headers: {'Content-Type': 'application/json'}, body: msg});
    const s = await r.json();
    said(s);
    if (s.status) take(s.status);
  } catch (e) { document.getElementById('said').textContent = 'no answer from the show (' + e + ')'; }
}
for (const b of document.querySelectorAll('button[data-name]'))
  b.addEventListener('click', () => send(b.dataset.name, b.dataset.arg ? Number(b.dataset.arg) : null));
"""

_PANEL_RENDER = """
function render(s, cue) {
  const quiet = s.phase === 'body' || s.phase === 'entry';
  const ph = s.error ? 'error: ' + s.error : (s.pending ? s.pending.toUpperCase() :
             (quiet ? s.phase : s.phase.toUpperCase()));
  return {'current-cue': cue(s.current), 'next-cue': s.next ? 'next: ' + cue(s.next) : '',
          'countdown': s.current ? s.countdown : '', 'phase': ph,
          'queued': s.queued && s.queued.length ? 'queued: cue ' + s.queued.join(', ') : ''};
}
"""

_LINE_RENDER = """
const CUE = new URLSearchParams(location.search).get('cue');
function render(s, cue) {
  const line = (s.lines || {})[CUE] || '';
  return {'line': line, 'countdown': s.countdown, 'phase': ''};
}
"""


def control_page(kind: str = "control", signed_in: bool = True) -> str:
    """The panel (``"control"``) or one cue cell's line (``"line"``); both get the status pushed and need no
    kernel. ``signed_in`` False: the page's ticket was used already (a saved notebook opened again)."""
    if not signed_in:
        return ('<!doctype html><html><head><meta charset="utf-8"><title>breathless show control</title></head>'
                '<body style="font-family:system-ui,sans-serif">This panel\'s one-time ticket was used already: '
                'run <code>show.widget()</code> (or the cue cell) again for a live panel.</body></html>')
    if kind == "line":   # the line's countdown is its own text (the page's #countdown is hidden)
        body = '<div id="line">…</div><div id="phase"></div><div id="countdown" hidden></div>'
        # a cue line polls: a notebook holds one per cue (38 in the workday show), and a browser keeps at
        # most 6 HTTP connections per server; open streams for them would starve the page's other requests
        script = _LINE_RENDER + _script("no answer from the show (was the kernel restarted?)", poll=500)
    else:
        buttons = "".join(f'<button id="{n}" data-name="{n}"{a}>{t}</button>' for n, t, a in (
            ("go", "GO", ""), ("hold", "HOLD", ""), ("skip", "SKIP", ""), ("back", "BACK", ""), ("stop", "STOP", "")))
        body = (f'<div>{buttons}</div><div><span id="current-cue">…</span><span id="countdown"></span> '
                '<span id="phase"></span></div><div id="next-cue"></div><div id="queued"></div><div id="said"></div>'
                '<div class="links"><a href="./" target="_blank">dancer display</a> · '
                '<a href="lighting" target="_blank">lighting</a></div>')
        script = _PANEL_RENDER + _PANEL_SCRIPT + _script("no answer from the show (was the kernel restarted?)",
                                                         push="panelConnect")
    return (f'<!doctype html><html><head><meta charset="utf-8"><title>breathless show control</title>'
            f'<style>{_PANEL_STYLE}</style></head><body>{body}<script>{script}</script></body></html>')


def parse_command(msg) -> tuple[str, int | None]:
    """A panel's command ``{"name": …, "arg": N | null}`` (POSTed or sent on its WebSocket) →
    ``(name, arg)``; a ValueError saying what to send otherwise."""
    if not isinstance(msg, dict) or not isinstance(msg.get("name"), str):
        raise ValueError('send {"name": "go" | "hold" | "skip" | "back" | "goto" | "stop", "arg": N}')
    arg = msg.get("arg")
    if arg is not None and (isinstance(arg, bool) or not isinstance(arg, (int, float))):
        raise ValueError(f"arg {arg!r}: give a whole number or null")
    return msg["name"], None if arg is None else int(arg)

class _Pushed(Exception):
    """Raised by the handler to hand its connection to the push thread: ``kind`` "sse" (``/events``)
    or "ws" (``/ws``, the panel's WebSocket: the status pushed, the buttons' commands back)."""

    def __init__(self, kind: str):
        super().__init__(kind)
        self.kind = kind


class CueDisplay:
    """Serve the display for ``status`` (a zero-argument callable returning the status dict).

    A bounded server. The kernel hands over a connection once its first bytes have come
    (``TCP_DEFER_ACCEPT``, :data:`READ_TIMEOUT_S`; one that says nothing waits in the kernel,
    costing us no descriptor), in arrival order, up to :data:`BACKLOG` queued. One acceptor
    thread keeps a waiting room of the connections whose request is not yet whole, reading
    them without blocking: a request is whole (head ≤ :data:`MAX_HEAD`, body ≤ :data:`MAX_BODY`)
    within :data:`READ_TIMEOUT_S` of its arrival or it is closed. At most
    :data:`MAX_CONNECTIONS` are open; when full, the oldest in the room is closed, so idle,
    slow or dribbling connections cannot lock the operator out, however fast they come back:
    a request that came whole (as a browser's does) never waits in the room. A whole request
    goes to one of :data:`WORKERS` fixed worker threads (one request per connection; a slow
    client can hold a worker only while it fails to read the answer); an ``/events`` stream
    goes to the one push thread, which writes the status to every panel when it changes (at
    most :data:`MAX_STREAMS`; a stream that does not read is dropped). Running out of
    descriptors (EMFILE) only delays new connections: the panel's stream, the console, OSC
    and the kernel's interrupt need none to HOLD.
    """

    def __init__(self, status, host: str = "127.0.0.1", port: int = 0, command=None, allowed_hosts=()):
        import selectors

        self.status = status
        self.command = command
        self.token = secrets.token_urlsafe(24) if command is not None else None   # the session cookie's value
        self._tickets: dict = {}        # one-time ticket → expiry (monotonic s); forgotten once exchanged
        self._lock = threading.Lock()
        self._closing = False
        self.refused_hosts = 0
        self.evicted = 0
        self._allowed = {"127.0.0.1", "localhost", "::1", host.lower()} | {h.lower() for h in allowed_hosts} | {
            h.strip().lower() for h in os.environ.get("BREATHLESS_ALLOWED_HOSTS", "").split(",") if h.strip()}
        try:
            family = socket.AF_INET6 if ":" in host else socket.AF_INET
            self.sock = socket.create_server((host, int(port)), family=family, backlog=BACKLOG, reuse_port=False)
        except (OSError, OverflowError, ValueError) as e:
            raise UserError(f"cue display on {host}:{port}: cannot listen there ({e}); give another --display "
                            "PORT (0 picks a free one) or an address of this machine for --display-host") from None
        if hasattr(socket, "TCP_DEFER_ACCEPT"):        # Linux: a connection reaches us with its request
            self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_DEFER_ACCEPT, int(READ_TIMEOUT_S))
        self.sock.setblocking(False)
        self._sel = selectors.DefaultSelector()
        self._sel.register(self.sock, selectors.EVENT_READ, None)
        self._pending: dict = {}        # the waiting room: connection → (arrived at (monotonic), its bytes so far)
        self._jobs: queue.Queue = queue.Queue()
        self._busy = 0
        self._streams: dict = {}        # connection → "sse" | "ws"
        self._fresh: set = set()        # streams that have not had the status yet
        self._inbox: dict = {}          # ws connection → bytes received, not yet a whole frame
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._wake_w.setblocking(False)
        self._threads = [threading.Thread(target=self._accept, name="cue-display", daemon=True),
                         threading.Thread(target=self._push, name="cue-display-push", daemon=True)]
        self._threads += [threading.Thread(target=self._work, name=f"cue-display-{k}", daemon=True)
                          for k in range(WORKERS)]
        self.thread = self._threads[0]
        self._handler = _handler_class(self)

    # -- addresses --------------------------------------------------------------------
    @property
    def url(self) -> str:
        host, port = self.sock.getsockname()[:2]
        return f"http://{host}:{port}/"

    @property
    def port(self) -> int:
        return int(self.sock.getsockname()[1])

    @property
    def server(self):      # the listening socket's owner, for code that asked for ``.server``
        return self

    @property
    def server_address(self):
        return self.sock.getsockname()

    def ticket(self) -> str:
        """A fresh one-time ticket (valid :data:`TICKET_S` s): the page exchanges it for the session cookie."""
        t = secrets.token_urlsafe(18)
        now = time.monotonic()
        with self._lock:
            self._tickets = {k: v for k, v in self._tickets.items() if v > now}
            if len(self._tickets) > 256:
                self._tickets.pop(next(iter(self._tickets)))
            self._tickets[t] = now + TICKET_S
        return t

    def _redeem(self, ticket: str) -> bool:
        with self._lock:
            expiry = self._tickets.pop(ticket, None)
        return expiry is not None and expiry > time.monotonic()

    def browser_url(self, path: str = "control", via: str = "auto", **query) -> str:
        """Where a browser opens ``path`` (with a one-time ticket, never the secret): ``via="loopback"``
        → ``http://127.0.0.1:PORT/…``; ``"proxy"`` → ``<base>/proxy/PORT/…`` through the Jupyter server
        (jupyter-server-proxy), the base being ``$BREATHLESS_JUPYTER_BASE``, ``$JUPYTERHUB_SERVICE_PREFIX``
        or ``/``; ``"auto"`` → the proxy when jupyter-server-proxy is installed, else loopback."""
        if via not in ("auto", "loopback", "proxy"):
            raise UserError(f"via={via!r}: use 'auto', 'loopback' or 'proxy'")
        if self.token and path in ("control", "line"):
            query["ticket"] = self.ticket()
        tail = path + ("?" + urlencode(query) if query else "")
        if via == "auto":
            via = "proxy" if importlib.util.find_spec("jupyter_server_proxy") else "loopback"
        if via == "proxy":
            base = os.environ.get("BREATHLESS_JUPYTER_BASE") or os.environ.get("JUPYTERHUB_SERVICE_PREFIX") or "/"
            return f"{base.rstrip('/')}/proxy/{self.port}/{tail}"
        return self.url + tail

    def notify(self):
        """Push the status to the panels now (after a press), not at the next tick."""
        try:
            self._wake_w.send(b"!")
        except OSError:   # full: a wake is pending anyway
            pass

    # -- threads ----------------------------------------------------------------------
    def _accept(self):
        import errno

        while not self._closing:
            try:
                events = self._sel.select(0.1)
            except (OSError, ValueError):
                return
            for key, _ in events:
                if key.fileobj is self.sock:
                    for _ in range(16):      # a few at a time: the waiting ones are looked at in between
                        try:
                            conn, _addr = self.sock.accept()
                        except BlockingIOError:
                            break
                        except OSError as e:   # EMFILE/ENFILE: no descriptor now; try again shortly
                            if e.errno in (errno.EMFILE, errno.ENFILE):
                                time.sleep(0.01)
                            break
                        self._admit(conn)
                elif key.fileobj in self._pending:   # (not if dropped earlier in this round to make room)
                    self._gather(key.fileobj)
            now = time.monotonic()
            for conn, (at, _) in list(self._pending.items()):
                if now - at > READ_TIMEOUT_S:
                    self._drop(conn)

    def _admit(self, conn):
        """A new connection: into the waiting room (full: the oldest there makes room), its request
        read as far as it has come — all of it already there (as TCP_DEFER_ACCEPT brings them) → to work."""
        import selectors

        with self._lock:
            full = len(self._pending) + self._busy + len(self._streams) >= MAX_CONNECTIONS
        if full and not self._make_room():
            conn.close()
            self.evicted += 1
            return
        conn.setblocking(False)
        self._pending[conn] = (time.monotonic(), b"")
        self._sel.register(conn, selectors.EVENT_READ, None)
        self._gather(conn)

    def _make_room(self) -> bool:
        """Close the oldest connection in the waiting room (one whose request has come whole meanwhile goes
        to work instead, and the next is looked at). False when the room is empty (every place is a
        request being answered or a stream)."""
        while self._pending:
            oldest = next(iter(self._pending))
            then = self._gather(oldest)
            if then == "waiting":
                self._drop(oldest)
                self.evicted += 1
            if then != "work":
                return True
        return False

    def _gather(self, conn) -> str:
        """Read what has come of ``conn``'s request (never blocking): "work" (whole: handed to a worker),
        "waiting" (still in the room) or "gone" (closed: it hung up, or its request is too large)."""
        at, got = self._pending[conn]
        try:
            more = conn.recv(MAX_REQUEST + 1 - len(got))
        except BlockingIOError:
            return "waiting"
        except OSError:
            more = b""
        if not more:
            self._drop(conn)
            return "gone"
        got += more
        size = _request_size(got)
        if size is None and len(got) <= MAX_HEAD:
            self._pending[conn] = (at, got)
            return "waiting"
        if size is None or size[0] > MAX_HEAD:
            try:
                for _ in range(4):              # what else came, read: a close with unread input would reset
                    conn.recv(1 << 16)          # the connection, and the client might not see the answer
            except OSError:
                pass
            try:
                conn.send(b"HTTP/1.1 431 Request Header Fields Too Large\r\nConnection: close\r\n"
                          b"Content-Length: 0\r\n\r\n")
            except OSError:
                pass
            self._drop(conn)
            return "gone"
        if len(got) < size[1]:
            self._pending[conn] = (at, got)
            return "waiting"
        self._sel.unregister(conn)
        del self._pending[conn]
        with self._lock:
            self._busy += 1
        self._jobs.put((conn, got))
        return "work"

    def _drop(self, conn):
        self._pending.pop(conn, None)
        try:
            self._sel.unregister(conn)
        except (KeyError, ValueError):
            pass
        conn.close()

    def _work(self):
        while True:
            job = self._jobs.get()
            if job is None:
                return
            conn, request = job
            pushed = None
            try:
                conn.setblocking(True)
                conn.settimeout(READ_TIMEOUT_S)
                self._handler(job, conn.getpeername(), self)
            except _Pushed as e:
                pushed = e.kind
            except Exception:  # noqa: BLE001 - one broken connection never ends the server
                pass
            finally:
                with self._lock:
                    self._busy -= 1
                    if pushed and len(self._streams) < MAX_STREAMS and not self._closing:
                        conn.setblocking(False)
                        self._streams[conn] = pushed
                        self._fresh.add(conn)
                        conn = None
                if pushed:
                    self.notify()
                if conn is not None:
                    try:
                        conn.close()
                    except OSError:
                        pass

    def _push(self):
        """The push thread: the status to every stream when it changes (and at once after a command);
        the panels' WebSocket frames read and obeyed here — a HOLD on a connection already open."""
        import selectors

        sel = selectors.DefaultSelector()
        sel.register(self._wake_r, selectors.EVENT_READ)
        watched: set = set()
        last, beat = None, 0.0
        while not self._closing:
            with self._lock:
                streams = dict(self._streams)
            for c in [c for c, kind in streams.items() if kind == "ws" and c not in watched]:
                sel.register(c, selectors.EVENT_READ)
                watched.add(c)
            for c in [c for c in watched if c not in streams]:
                try:
                    sel.unregister(c)
                except (KeyError, ValueError):
                    pass
                watched.discard(c)
            try:
                events = sel.select(PUSH_S)
            except (OSError, ValueError):
                events = []
            for key, _ in events:
                if key.fileobj is self._wake_r:
                    try:
                        while self._wake_r.recv(4096):
                            pass
                    except OSError:
                        pass
                else:
                    try:
                        self._ws_read(key.fileobj)
                    except Exception:  # noqa: BLE001 - one broken panel connection: it is closed, the rest go on
                        self._end_stream(key.fileobj)
            with self._lock:
                streams = dict(self._streams)
            if not streams:
                last = None
                continue
            try:
                text = json.dumps(self.status())
            except Exception as e:  # noqa: BLE001 - the page says why
                text = json.dumps({"error": str(e)})
            now = time.monotonic()
            with self._lock:
                fresh, self._fresh = self._fresh, set()
            if text == last and not fresh and now - beat < KEEPALIVE_S:
                continue
            sse = f"data: {text}\n\n".encode()
            ws = _ws_frame(f'{{"state": {text}}}'.encode())
            for c, kind in streams.items():
                if text != last or c in fresh:
                    out = sse if kind == "sse" else ws
                else:
                    out = b": keep-alive\n\n" if kind == "sse" else b"\x89\x00"      # a WebSocket ping
                self._send(c, out)
            last, beat = text, now
        sel.close()

    def _send(self, c, data: bytes):
        try:
            if c.send(data) < len(data):       # a page that does not read: dropped, it reconnects
                self._end_stream(c)
        except OSError:
            self._end_stream(c)

    def _ws_read(self, c):
        """Read a panel's WebSocket frames (masked, ≤ 125 bytes each, whole: anything else ends it)."""
        try:
            data = c.recv(4096)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            self._end_stream(c)
            return
        buf = self._inbox.get(c, b"") + data
        while len(buf) >= 2:
            fin, opcode, masked, size = buf[0] & 0x80, buf[0] & 0x0F, buf[1] & 0x80, buf[1] & 0x7F
            if not fin or not masked or size > 125 or opcode not in (0x1, 0x8, 0x9, 0xA):
                self._send(c, b"\x88\x02\x03\xf0")    # close: 1008, a frame this server does not take
                self._end_stream(c)
                return
            if len(buf) < 6 + size:
                break
            mask, body = buf[2:6], buf[6:6 + size]
            payload = bytes(b ^ mask[k % 4] for k, b in enumerate(body))
            buf = buf[6 + size:]
            if opcode == 0x8:
                self._send(c, b"\x88\x00")
                self._end_stream(c)
                return
            if opcode == 0x9:
                self._send(c, b"\x8a" + bytes([len(payload)]) + payload)
            elif opcode == 0x1:
                self._send(c, _ws_frame(json.dumps(self._obey(payload)).encode()))
        if len(buf) > 256:
            self._end_stream(c)
            return
        self._inbox[c] = buf

    def _obey(self, payload: bytes) -> dict:
        """A command from a panel's WebSocket: ``{"name": …, "arg": …}`` → ``{"said": …}`` or ``{"error": …}``
        (whatever the callback raises is told to the panel: the push thread serves on)."""
        try:
            result = self.command(*parse_command(json.loads(payload.decode("utf-8"))))
        except (ValueError, UserError) as e:
            return {"error": str(e)}
        except Exception as e:  # noqa: BLE001 - a broken command never silences the other panels
            return {"error": f"{type(e).__name__}: {e}"}
        self.notify()
        return {"said": result.get("said", ""), "state": result}

    def _end_stream(self, c):
        with self._lock:
            self._streams.pop(c, None)
            self._inbox.pop(c, None)
        try:
            c.close()
        except OSError:
            pass

    def learn_host(self, host_header: str | None):
        """Answer to this name too: the Host of a request that brought a valid one-time ticket (the
        Jupyter server's name, seen through jupyter-server-proxy: a JupyterHub's, a tunnel's)."""
        name = _host_name(host_header)
        if name and len(self._allowed) < 64:
            self._allowed.add(name)

    def host_allowed(self, host_header: str | None) -> bool:
        """The request's ``Host`` names this server (a DNS-rebinding page's own name is refused)."""
        return _host_name(host_header) in self._allowed

    def start(self) -> "CueDisplay":
        for t in self._threads:
            t.start()
        return self

    def close(self):
        self._closing = True
        self.notify()
        for _ in range(WORKERS):
            self._jobs.put(None)
        for t in self._threads:
            if t.is_alive() and t is not threading.current_thread():
                t.join(2)
        for conn in list(self._pending):
            self._drop(conn)
        with self._lock:
            streams, self._streams = list(self._streams), {}
        for c in streams:
            try:
                c.close()
            except OSError:
                pass
        try:
            self._sel.close()
        except (OSError, ValueError):
            pass
        self._wake_r.close()
        self._wake_w.close()
        self.sock.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.close()


def _request_size(got: bytes) -> tuple[int, int] | None:
    """Where the head of the HTTP request whose first bytes are ``got`` ends, and the request's whole
    length (the head and the body its ``Content-Length`` announces); None while the head has not ended.
    A body this server does not take (chunked, an unreadable or too large length) is not waited for:
    the head alone is answered (with its error)."""
    end = got.find(b"\r\n\r\n")
    end = end + 4 if end >= 0 else -1
    bare = got.find(b"\n\n")
    if bare >= 0 and (end < 0 or bare + 2 < end):
        end = bare + 2
    if end < 0:
        return None
    for line in got[:end].split(b"\n")[1:]:
        name, _, value = line.partition(b":")
        if name.strip().lower() == b"content-length":
            try:
                body = int(value.strip())
            except ValueError:
                return end, end
            return end, end + body if 0 <= body <= MAX_BODY else end
    return end, end


def _ws_frame(payload: bytes) -> bytes:
    """One unmasked WebSocket text frame (server to browser)."""
    n = len(payload)
    if n < 126:
        head = bytes([0x81, n])
    elif n < 65536:
        head = bytes([0x81, 126]) + n.to_bytes(2, "big")
    else:
        head = bytes([0x81, 127]) + n.to_bytes(8, "big")
    return head + payload


def _host_name(host_header: str | None) -> str:
    """``"Example.org:8888"`` → ``"example.org"``, ``"[::1]:80"`` → ``"::1"`` ("" for none)."""
    host = (host_header or "").strip().lower()[:256]
    if host.startswith("["):
        return host[1:].split("]")[0]
    return host.split(":")[0] if host.count(":") == 1 else host


def _handler_class(display):
    from http.server import BaseHTTPRequestHandler

    class Handler(BaseHTTPRequestHandler):
        timeout = READ_TIMEOUT_S

        def setup(self):          # the request, whole, was read in the waiting room; the answer goes out here
            self.connection, request = self.request
            self.connection.settimeout(READ_TIMEOUT_S)
            self.rfile = io.BytesIO(request)
            self.wfile = self.connection.makefile("wb")

        def _cookie_ok(self) -> bool:
            from http.cookies import CookieError, SimpleCookie

            try:
                jar = SimpleCookie(self.headers.get("Cookie", "")[:4096])
            except CookieError:
                return False
            c = jar.get(f"breathless_{display.port}")
            return c is not None and secrets.compare_digest(c.value, display.token)

        def _authorised(self) -> bool:
            if display.token is None:
                return False
            given = self.headers.get("X-Breathless-Token", "")
            return (bool(given) and secrets.compare_digest(given, display.token)) or self._cookie_ok()

        def _host_ok(self) -> bool:
            if display.host_allowed(self.headers.get("Host")):
                return True
            display.refused_hosts += 1
            self._json(421, {"error": "this server answers only to its own names (127.0.0.1, localhost, "
                                      "--display-host, $BREATHLESS_ALLOWED_HOSTS)"})
            return False

        def do_GET(self):  # noqa: N802 - http.server's name
            path, _, query = self.path.partition("?")
            ticket = ""
            if path in ("/control", "/line") and display.command is not None:
                from urllib.parse import parse_qs

                ticket = (parse_qs(query[:2048]).get("ticket") or [""])[0]
                ticket = ticket if ticket and display._redeem(ticket) else ""
                if ticket:     # the operator's own page (only the notebook had the ticket): its Host is ours
                    display.learn_host(self.headers.get("Host"))
            if not self._host_ok():
                return
            extra = []
            if path == "/state":
                body, kind = json.dumps(display.status()).encode(), "application/json"
            elif path == "/events":
                self.send_response(200)
                self.send_header("Content-Type", "text/event-stream")
                self.send_header("Cache-Control", "no-store")
                self.send_header("X-Accel-Buffering", "no")
                self.end_headers()
                self.wfile.flush()
                raise _Pushed("sse")
            elif path == "/ws" and display.command is not None:
                self._websocket()
                return
            elif path in ("/", "/index.html"):
                body, kind = page(display.status()).encode(), "text/html; charset=utf-8"
            elif path == "/lighting":
                body, kind = page(display.status(), "lighting").encode(), "text/html; charset=utf-8"
            elif path in ("/control", "/line") and display.command is not None:
                if ticket:
                    extra.append(("Set-Cookie", f"breathless_{display.port}={display.token}; HttpOnly; "
                                                "SameSite=Strict"))
                    ok = True
                else:
                    ok = self._cookie_ok()
                body = control_page(path[1:], signed_in=ok).encode()
                kind = "text/html; charset=utf-8"
            else:
                self.send_error(404, "try / (dancer), /lighting or /state")
                return
            self._reply(200, body, kind, extra)

        def _origin_ok(self) -> bool:
            origin = self.headers.get("Origin")
            if origin is not None and not display.host_allowed(origin.split("//", 1)[-1]) and \
                    origin.split("//", 1)[-1].lower() != (self.headers.get("Host") or "").lower():
                self._json(403, {"error": f"a command from {origin[:80]} is refused (another site's page)"})
                return False
            return True

        def _websocket(self):
            """The panel's WebSocket (RFC 6455 handshake); the push thread serves it from here on."""
            import base64
            import hashlib

            key = self.headers.get("Sec-WebSocket-Key", "")
            if self.headers.get("Upgrade", "").lower() != "websocket" or not key or len(key) > 64:
                self._json(400, {"error": "a WebSocket handshake is expected here"})
                return
            if not self._origin_ok():
                return
            if not self._authorised():
                self._json(403, {"error": "this control server needs its session (open the panel from the "
                                          "show: show.widget())"})
                return
            accept = base64.b64encode(hashlib.sha1((key + "258EAFA5-E914-47DA-95CA-C5AB0DC85B11").encode())
                                      .digest()).decode()
            self.send_response(101, "Switching Protocols")
            self.send_header("Upgrade", "websocket")
            self.send_header("Connection", "Upgrade")
            self.send_header("Sec-WebSocket-Accept", accept)
            self.end_headers()
            self.wfile.flush()
            raise _Pushed("ws")

        def do_POST(self):  # noqa: N802 - http.server's name
            if not self._host_ok():
                return
            if self.path.split("?")[0] != "/command" or display.command is None:
                self.send_error(404, "commands go to POST /command (on a show's control server)")
                return
            if not self._origin_ok():
                return
            if not self._authorised():
                self._json(403, {"error": "this control server needs its session (open the panel from the "
                                          "show: show.widget())"})
                return
            try:
                size = int(self.headers.get("Content-Length") or 0)
                if not 0 <= size <= MAX_BODY:
                    raise ValueError("a command is a few bytes of JSON")
                result = display.command(*parse_command(json.loads(self.rfile.read(size) or b"{}")))
            except (ValueError, UserError) as e:
                self._json(400, {"error": str(e)})
                return
            display.notify()
            self._json(200, {"said": result.get("said", ""), "status": result})

        def _json(self, code, data):
            self._reply(code, json.dumps(data).encode(), "application/json")

        def _reply(self, code, body, kind, extra=()):
            self.send_response(code)
            self.send_header("Content-Type", kind)
            self.send_header("Cache-Control", "no-store")
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Connection", "close")
            for k, v in extra:
                self.send_header(k, v)
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):
            pass

    return Handler
