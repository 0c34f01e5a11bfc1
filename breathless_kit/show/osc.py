"""OSC in: QLab, a lighting desk or any OSC sender runs the show — only with the show's secret.

Addresses (cue numbers from 1, as on the display)::

    /breathless/go    COUNTER MAC     GO (start the next cue; continues a held one)
    /breathless/skip  [N] COUNTER MAC skip N cues (default 1; negative goes back)
    /breathless/back  COUNTER MAC     back one cue
    /breathless/goto  N COUNTER MAC   go to cue N
    /breathless/hold                  HOLD: the arm comes to rest where it is (no secret needed)
    /breathless/stop                  STOP (no secret needed)
    /breathless/state                 reply /breathless/state with: cue number (0: none), cue count,
                                      phase, current label, seconds left (float), next label

The commands that can start the arm carry a counter (decimal, larger than the last one
accepted — the kit's sender uses the microseconds since 1970 — so a recorded datagram
replayed later is refused) and an HMAC-SHA256 over the address, the number and the counter
with the show's secret (:func:`~.osc_gate.canonical`); ``breathless osc-send`` makes them
(the README shows the QLab script cue). HOLD and STOP stay open: a stranger stopping the
arm disrupts the show; it cannot hurt the dancer. UDP source addresses prove nothing, so
the allow-list (``--osc-allow``) only trims noise; the secret is what authorises.

Replies (``/breathless/state``, ``/breathless/error``) go only to the address configured
with ``--osc-reply HOST:PORT`` (``reply=``), never to a packet's claimed source (no
reflector); without one nothing is sent back.

The datagrams are read, parsed (a bounded parser of our own: exact addresses, no bundles,
no timetags, no patterns) and authenticated by a separate process (:mod:`.osc_gate`) that
can only deliver fixed-size records over a pipe; this process never parses untrusted
bytes, so no datagram can hold its GIL or sleep its thread. Given the show's robot
(``robot=``), the gate also gets the driver process's stop stamp: an OSC HOLD or STOP then
starts the arm's ramp straight from the gate, even while this process is stuck. The secret lives in a 0600
file in the show's 0700 state folder (``osc.secret``, made on first use) or where
``--osc-secret`` says; the last accepted counter beside it (``osc.counter``).
"""
from __future__ import annotations

import collections
import ipaddress
import json
import os
import secrets
import subprocess
import sys
import threading
import time
from pathlib import Path

from ..core.errors import UserError
from . import osc_gate
from .osc_gate import ADDRESSES, COMMAND, DROPPED, MOVING, RECORD, STATE, WHY, canonical, encode, sign  # noqa: F401

PREFIX = "/breathless"
ACTIONS = ("go", "hold", "skip", "back", "goto", "stop")


def parse_listen(text) -> tuple[str, int]:
    """``"PORT"`` or ``"HOST:PORT"`` → ``(host, port)`` (host 127.0.0.1 by default)."""
    host, sep, port = str(text).strip().rpartition(":")
    host = host.strip("[]") if sep else "127.0.0.1"
    try:
        port_n = int(port)
        if not 0 <= port_n < 65536:
            raise ValueError
        ipaddress.ip_address(host or "127.0.0.1")
    except ValueError:
        raise UserError(f"--osc-in {text}: give PORT or ADDRESS:PORT, e.g. 53100 (this machine only) or "
                        "192.168.1.20:53100 (this laptop's LAN address) with --osc-allow") from None
    return host or "127.0.0.1", port_n


def parse_allow(items) -> list:
    """``"192.168.1.30,10.0.0.0/24"`` (or a list of them) → networks; a clear error naming a bad one."""
    if isinstance(items, str):
        items = items.split(",")
    nets = []
    for item in items or ():
        item = str(item).strip()
        if not item:
            continue
        try:
            nets.append(ipaddress.ip_network(item, strict=False))
        except ValueError:
            raise UserError(f"--osc-allow {item}: give sender IP addresses or networks, comma-separated "
                            "(e.g. 192.168.1.30 or 192.168.1.0/24)") from None
    return nets


def runner_command(runner):
    """An :class:`OscControl` ``command`` for a bare :class:`~breathless_kit.show.runner.Runner` (the console)."""

    def command(name, arg=None):
        if name == "back":
            name, arg = "skip", -1
        elif name == "goto":
            cues = runner.status()["cues"]
            if not 1 <= int(arg) <= cues:
                raise ValueError(f"goto {arg}: this show has cues 1–{cues}")
            arg = int(arg) - 1
        runner.command(name, arg)
        return runner.status()

    return command


def load_secret(path, create: bool = True, flag: str = "--osc-secret") -> bytes:
    """The show's OSC secret from ``path`` (64 hex digits); made (0600) when missing and ``create``.

    A secret file that others can read is refused (``chmod 600`` it): it is the key to the arm."""
    path = Path(path)
    if create and not path.exists():
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
        except FileExistsError:
            pass
        except OSError as e:
            raise UserError(f"{flag} {path}: cannot create it ({e.strerror}); give another file") from None
        else:
            with os.fdopen(fd, "w") as f:
                f.write(secrets.token_hex(32) + "\n")
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError as e:
        raise UserError(f"{flag} {path}: cannot read it ({e.strerror}); give the show's secret file "
                        "(made by the show in its state folder, osc.secret)") from None
    with os.fdopen(fd) as f:
        st = os.fstat(f.fileno())
        if st.st_mode & 0o077:
            raise UserError(f"{flag} {path}: other users can read it; run `chmod 600 {path}` "
                            "(it is the key that moves the arm)")
        text = f.read(200).strip()
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) < 16:
        raise UserError(f"{flag} {path}: give a file holding 32 to 64 hex digits (the show makes one: "
                        "osc.secret in its state folder)")
    return key


def parse_reply(text) -> tuple[str, int] | None:
    """``--osc-reply HOST:PORT`` → ``(host, port)``; None for none."""
    if text in (None, ""):
        return None
    if isinstance(text, (tuple, list)):
        host, port = text
    else:
        host, sep, port = str(text).strip().rpartition(":")
        host = host.strip("[]")
        if not sep:
            host = "127.0.0.1"
    try:
        port = int(port)
        ipaddress.ip_address(host)
        if not 0 < port < 65536:
            raise ValueError
    except ValueError:
        raise UserError(f"--osc-reply {text}: give ADDRESS:PORT of the machine that wants the replies "
                        "(e.g. 192.168.1.30:53001)") from None
    return host, port


def send_command(to, name: str, arg=None, secret: bytes | None = None, counter: int | None = None) -> bytes:
    """Send one breathless OSC command to ``to`` (``(host, port)``): signed when it moves the arm.
    Returns the datagram (``breathless osc-send``'s core)."""
    import socket

    if name not in ADDRESSES:
        raise UserError(f"osc-send {name}: use go, hold, skip [N], back, goto N, stop or state")
    if name == "goto" and arg is None:
        raise UserError("osc-send goto needs the cue number, e.g. osc-send 53100 goto 5")
    if name in MOVING:
        if secret is None:
            raise UserError(f"osc-send {name} moves the arm: give --secret FILE (the show's osc.secret)")
        args = sign(secret, name, arg, counter)
    else:
        args = []
    data = encode(f"{PREFIX}/{name}", args)
    family = socket.AF_INET6 if ":" in to[0] else socket.AF_INET
    with socket.socket(family, socket.SOCK_DGRAM) as s:
        s.sendto(data, (to[0], int(to[1])))
    return data


class OscControl:
    """Listen for the show's OSC commands and call ``command(name, arg)`` (:meth:`LiveShow.press`'s
    signature: ``goto`` takes the cue number from 1); ``status()`` answers ``/breathless/state``.

    ``secret``: the key (bytes) or the secret file's path (made when missing); ``reply``:
    ``(host, port)`` or ``"HOST:PORT"`` for replies; ``counter``: the file keeping the last
    accepted counter (default beside a secret file). ``events`` keeps the last 200
    ``(address, args, outcome)``; ``dropped`` counts the datagrams the gate dropped, by reason
    (``refused`` is their sum).
    """

    def __init__(self, command, status, listen="127.0.0.1:53100", allow=(), secret=None, reply=None,
                 counter=None, robot=None):
        import socket

        host, port = parse_listen(listen) if isinstance(listen, (str, int)) else (listen[0], int(listen[1]))
        self.allow = parse_allow(allow)
        loopback = ipaddress.ip_address(host).is_loopback
        if not loopback and not self.allow:
            raise UserError(f"--osc-in {host}:{port} listens beyond this machine: give --osc-allow with the "
                            "addresses of the machines that may send (e.g. the QLab Mac's 192.168.1.30)")
        if not self.allow:
            self.allow = [ipaddress.ip_network("127.0.0.0/8"), ipaddress.ip_network("::1/128")]
        if secret is None:
            raise UserError("OSC in needs the show's secret (open_show makes osc.secret in its state folder; "
                            "breathless show --osc-secret FILE)")
        self.secret_path = None if isinstance(secret, (bytes, bytearray)) else Path(secret)
        self._secret = bytes(secret) if self.secret_path is None else load_secret(self.secret_path)
        self.counter_path = Path(counter) if counter else (
            self.secret_path.with_name("osc.counter") if self.secret_path else None)
        self.reply = parse_reply(reply)
        self.command, self.status = command, status
        self.robot = robot          # a zero-argument callable: the show's robot now (for its stop stamp)
        self._stop_for = None       # the stop channel handed to the gate
        self.events: collections.deque = collections.deque(maxlen=200)
        self.dropped = dict.fromkeys(WHY, 0)
        self.delivered = 0
        self._closing = False
        self._lock = threading.Lock()
        family = socket.AF_INET6 if ipaddress.ip_address(host).version == 6 else socket.AF_INET
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, port))
        except (OSError, OverflowError) as e:
            self.sock.close()
            raise UserError(f"--osc-in {host}:{port}: cannot listen there ({e}); give another port, or an "
                            "address of this machine") from None
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 18)
        self.proc = None
        self._spawn()
        self.thread = threading.Thread(target=self._read, name="osc-in", daemon=True)

    # -- the gate process ---------------------------------------------------------------
    def _last_counter(self) -> int:
        try:
            return int(self.counter_path.read_text().strip()) if self.counter_path else 0
        except (OSError, ValueError):
            return 0

    def _spawn(self):
        import socket

        r, w = os.pipe()
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
        fd = self.sock.fileno()
        try:
            proc = subprocess.Popen([sys.executable, "-I", "-S", osc_gate.__file__, str(fd), str(w),
                                     str(theirs.fileno())],
                                    pass_fds=(fd, w, theirs.fileno()), stdin=subprocess.PIPE,
                                    stdout=subprocess.DEVNULL, env={"PATH": os.environ.get("PATH", "")})
        finally:
            os.close(w)
            theirs.close()
        self._ctl, self._stop_for = ours, None
        config = {"secret": self._secret.hex(), "last": max(self._last_counter(), getattr(self, "_last", 0)),
                  "allow": [str(n) for n in self.allow]}
        proc.stdin.write(json.dumps(config).encode())
        proc.stdin.close()
        self.proc, self._pipe = proc, r

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def refused(self) -> int:
        return sum(v for k, v in self.dropped.items() if k != "repeated")

    @property
    def address(self) -> tuple[str, int]:
        return self.sock.getsockname()[:2]

    def allowed(self, sender: str) -> bool:
        return osc_gate._allowed(self.allow, sender)

    def start(self) -> "OscControl":
        self.thread.start()
        return self

    def close(self):
        self._closing = True
        proc = self.proc
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait(5)
        self.thread.join(2) if self.thread.is_alive() else None
        try:
            os.close(self._pipe)
        except OSError:
            pass
        self._ctl.close()
        self.sock.close()

    def _hand_stop_channel(self):
        """Give the gate the driver's stop stamp (again when the robot changed); see :class:`~.osc_gate.StopStamp`."""
        import socket

        robot = self.robot() if self.robot is not None else None
        channel = getattr(robot, "stop_channel", None)
        key = (id(robot), channel() if channel else None)
        if key == self._stop_for:
            return
        try:
            if channel is not None:
                fd, offset = channel()
                socket.send_fds(self._ctl, [str(offset).encode()], [fd])
            else:
                self._ctl.send(b"0")
            self._stop_for = key
        except OSError:
            pass

    def _read(self):
        import select

        buf = b""
        while not self._closing:
            self._hand_stop_channel()
            if not select.select([self._pipe], [], [], 0.25)[0]:
                continue
            try:
                chunk = os.read(self._pipe, RECORD.size * 64)
            except OSError:
                chunk = b""
            if not chunk:                      # the gate ended: say so and start another one
                if self._closing:
                    return
                self.events.append(("gate", [], f"the OSC gate process ended ({self.proc.poll()}); restarted"))
                time.sleep(0.5)                # (not a busy loop if it cannot start)
                try:
                    os.close(self._pipe)
                except OSError:
                    pass
                self._ctl.close()
                self._spawn()
                buf = b""
                continue
            buf += chunk
            while len(buf) >= RECORD.size:
                record, buf = RECORD.unpack(buf[:RECORD.size]), buf[RECORD.size:]
                try:
                    self._deliver(*record)
                except Exception as e:  # noqa: BLE001 - one bad command never ends OSC in
                    self.events.append(("?", [], f"error: {e}"))

    def _deliver(self, kind, action, arg, counter, _extra):
        if kind == DROPPED:
            self.dropped[WHY[action]] = counter
            return
        name = ADDRESSES[action - 1]
        address = f"{PREFIX}/{name}"
        if kind == STATE:
            if self.reply is None:
                self.events.append((address, [], "state: no --osc-reply address, nothing sent"))
                return
            self._reply(f"{PREFIX}/state", state_args(self.status()))
            self.events.append((address, [], "state"))
            return
        if name in MOVING:
            self._last = counter
            self._save_counter(counter)
        value = None if name in ("go", "back", "hold", "stop") else arg
        try:
            result = self.command(name, value)
            outcome = (result or {}).get("said", name) if isinstance(result, dict) else name
        except (ValueError, UserError) as e:
            outcome = f"refused: {e}"
            self._reply(f"{PREFIX}/error", [str(e)])
        self.delivered += 1
        self.events.append((address, [] if value is None else [value], outcome))

    def _save_counter(self, counter: int):
        if self.counter_path is None:
            return
        from ..core.files import PRIVATE, atomic_write_text

        try:
            atomic_write_text(self.counter_path, f"{counter}\n", mode=PRIVATE)
        except OSError as e:   # the gate still refuses replays while it runs
            self.events.append(("counter", [], f"could not save {self.counter_path}: {e}"))

    def _reply(self, address, args):
        if self.reply is None:
            return
        try:
            self.sock.sendto(encode(address, args), self.reply)
        except OSError:   # a listener that is gone: nothing to tell
            pass


def state_args(status: dict) -> list:
    """The ``/breathless/state`` reply's arguments for a runner status."""
    cur, nxt = status.get("current"), status.get("next")
    return [int(cur["number"]) if cur else 0, int(status.get("cues", 0)), str(status.get("phase", "")),
            cur["label"] if cur else "", float(status.get("countdown_s", 0.0)), nxt["label"] if nxt else ""]
