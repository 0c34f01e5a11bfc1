"""OSC in, run as an attacker would: signed commands drive a real show; unsigned, forged, replayed and
hostile datagrams (sent as uid ``nobody`` where the test can become it) never move the arm and never
slow HOLD; replies go only to the configured address; the parser is checked against python-osc."""
import json
import os
import random
import shutil
import socket
import struct
import subprocess
import time
import urllib.request
from pathlib import Path

import pytest

from breathless_kit.core.errors import UserError
from breathless_kit.show.live import open_show
from breathless_kit.show.osc import OscControl, load_secret, parse_allow, parse_listen, send_command
from breathless_kit.show.osc_gate import Gate, OscError, encode, parse, sign

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "media" / "show" / "short"

# the findings of issue 17, byte for byte
FAR_TIMETAG_BUNDLE = (b"#bundle\0" + struct.pack("!Q", 0xFFFFFFFF00000000) + struct.pack("!i", 16)
                      + b"/breathless/go\0\0,\0\0\0")                                    # 44 bytes
NEGATIVE_SIZE_BUNDLE = b"#bundle\0" + struct.pack("!Q", 1) + struct.pack("!i", -8)       # 20 bytes
BACKTRACKING_PATTERN = b"/**********/**********!\0"                                      # 24 bytes (23 + NUL)
WILDCARD = b"/breathless/*\0\0\0,\0\0\0"
HOSTILE = [FAR_TIMETAG_BUNDLE, NEGATIVE_SIZE_BUNDLE, BACKTRACKING_PATTERN, WILDCARD,
           encode("/breathless/go", []), encode("/breathless/goto", [2]), b"\xff" * 1500,
           b"/breathless/go\0\0,s\0\0" + b"x" * 900]


def wait_for(cond, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end and not cond():
        time.sleep(0.005)
    return cond()


def nobody_can_run() -> bool:
    if os.getuid() != 0 or not shutil.which("setpriv"):
        return False
    r = subprocess.run(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "/usr/bin/python3", "-I",
                        "-c", "import os; print(os.getuid())"], capture_output=True, text=True, timeout=20)
    return r.returncode == 0 and r.stdout.strip() == "65534"


SEND = ("import socket, sys\n"
        "s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)\n"
        "for h in sys.argv[3:]:\n"
        "    s.sendto(bytes.fromhex(h), (sys.argv[1], int(sys.argv[2])))\n")


def as_attacker(address, datagrams):
    """Send ``datagrams`` to ``address`` from another uid (nobody) when the test can become it, else from here."""
    if NOBODY:
        for k in range(0, len(datagrams), 200):
            subprocess.run(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "/usr/bin/python3", "-I",
                            "-c", SEND, address[0], str(address[1])] + [d.hex() for d in datagrams[k:k + 200]],
                           check=True, timeout=60)
    else:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for d in datagrams:
                s.sendto(d, address)


NOBODY = nobody_can_run()


@pytest.fixture
def listener():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(3)
    yield s
    s.close()


@pytest.fixture
def show(tmp_path, listener):
    live = open_show(SHORT, state=tmp_path / "state.json", audio=False, realtime=True, wait=False, via="loopback",
                     osc_in="127.0.0.1:0", osc_reply="127.0.0.1:%d" % listener.getsockname()[1])
    yield live
    live.close()


def reply(listener):
    from pythonosc.osc_message import OscMessage

    m = OscMessage(listener.recv(2048))
    return m.address, m.params


def test_signed_commands_drive_the_show_and_replies_go_only_to_the_configured_address(show, listener, tmp_path):
    secret_file = tmp_path / "osc.secret"
    assert secret_file.stat().st_mode & 0o777 == 0o600 and (tmp_path.stat().st_mode & 0o777) == 0o700
    key = load_secret(secret_file, create=False)
    to = show.osc.address
    send_command(to, "goto", 2, secret=key)
    send_command(to, "go", secret=key)
    assert wait_for(lambda: show.status()["phase"] == "body" and show.status()["playing"] == 2, 10)
    send_command(to, "hold")                                         # HOLD needs no secret
    assert wait_for(lambda: show.status()["phase"] == "held", 3)
    assert show.status()["arm_speed"] == 0.0
    # /state with a claimed reply port: the reply goes to --osc-reply, not to the packet's source
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as claimed:
        claimed.bind(("127.0.0.1", 0))
        claimed.settimeout(0.5)
        claimed.sendto(encode("/breathless/state", [claimed.getsockname()[1]]), to)
        address, (number, cues, phase, label, left, nxt) = reply(listener)
        with pytest.raises(socket.timeout):
            claimed.recv(2048)
    assert (address, number, cues, phase, label, nxt) == ("/breathless/state", 2, 7, "held", "Alarm", "Teach me")
    send_command(to, "go", secret=key)
    assert wait_for(lambda: show.status()["phase"] == "body", 3)
    send_command(to, "goto", 99, secret=key)                         # refused, the reason to the reply address
    address, params = reply(listener)
    assert address == "/breathless/error" and "cues 1–7" in params[0]
    send_command(to, "stop")
    assert wait_for(lambda: show.status()["phase"] == "stopped" and show.status()["playing"] is None, 5)
    outcomes = [(e[0], e[2]) for e in show.osc.events]
    assert outcomes[0] == ("/breathless/goto", "GOTO: cue 2") and outcomes[1] == ("/breathless/go", "GO: cue 2")
    assert ("/breathless/hold", "HOLD: the arm comes to rest; GO continues") in outcomes
    assert show.osc.refused == 0
    assert int((tmp_path / "osc.counter").read_text()) > 0          # the last counter survives a restart


def test_no_unsigned_forged_or_replayed_command_moves_the_arm(show, tmp_path):
    key = load_secret(tmp_path / "osc.secret", create=False)
    to = show.osc.address
    good = encode("/breathless/goto", sign(key, "goto", 2))
    send_command(to, "hold")
    as_attacker(to, [encode("/breathless/goto", [2]), encode("/breathless/go", []),            # no secret
                     encode("/breathless/go", sign(b"a guess at the secret", "go")),          # a wrong one
                     encode("/breathless/go", sign(key, "goto", 2)[1:]),                      # goto's MAC on go
                     encode("/breathless/goto", ["3"] + sign(key, "goto", 2)[1:])])           # another cue
    assert wait_for(lambda: show.osc.dropped["no secret"] == 2 and show.osc.dropped["bad secret"] == 3, 5), \
        show.osc.dropped
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:     # the operator's real command, once …
        s.sendto(good, to)
    assert wait_for(lambda: show.status()["current"]["number"] == 2, 5)
    as_attacker(to, [good, good])                                    # … recorded and replayed: refused
    assert wait_for(lambda: show.osc.dropped["replayed"] == 2, 5), show.osc.dropped
    time.sleep(0.3)
    assert show.status()["playing"] is None and show.status()["arm_speed"] == 0.0
    assert [e[0] for e in show.osc.events if e[0] != "/breathless/hold"] == ["/breathless/goto"]
    # the counter outlives the process: a new gate refuses the same datagram
    show.osc.close()
    again = OscControl(lambda *a: pytest.fail("a replay got through"), show.status, "127.0.0.1:0",
                       secret=tmp_path / "osc.secret").start()
    try:
        as_attacker(again.address, [good])
        assert wait_for(lambda: again.dropped["replayed"] == 1, 5)
    finally:
        again.close()


def test_the_parser_refuses_every_hostile_shape_and_reads_what_python_osc_writes():
    from pythonosc.osc_message_builder import OscMessageBuilder

    gate = Gate(b"k" * 32)
    why = {}
    for d in HOSTILE + [b"/breathless/go", b"/breathless/hold\0\0\0\0,ib\0" + b"\0" * 8,
                        b"/breathless/hold\0\0\0\0,i\0\0\0\0",          # an int past the end
                        b"/breathless/hold\0\0\0\0,s\0\0abcd",          # a string without its NUL
                        b"/breathless/hold\0\0\0\0,\0\0\0\0\0\0\0"]:    # bytes after the last argument
        with pytest.raises(OscError) as e:
            gate.check(d)
        why[d] = e.value.why
    assert why[FAR_TIMETAG_BUNDLE] == 2 and why[BACKTRACKING_PATTERN] == 1 and why[WILDCARD] == 1
    t0 = time.perf_counter()
    for _ in range(200):
        with pytest.raises(OscError):
            parse(b"/" + b"*" * 120 + b"!\0\0")
    assert time.perf_counter() - t0 < 2.0                            # no regex, no backtracking: linear
    rng = random.Random(7)
    for _ in range(300):                                              # a second implementation agrees
        b = OscMessageBuilder(address="/breathless/" + rng.choice(["hold", "stop", "state"]))
        args = []
        for _ in range(rng.randint(0, 4)):
            a = rng.choice([rng.randint(-2**31, 2**31 - 1), rng.uniform(-1e6, 1e6),
                            "".join(rng.choice("abc xyz09") for _ in range(rng.randint(0, 40)))])
            b.add_arg(a)
            args.append(a)
        name, got = parse(b.build().dgram)
        assert name in ("hold", "stop", "state") and len(got) == len(args)
        for x, y in zip(got, args):
            assert x == pytest.approx(y, rel=1e-6) if isinstance(y, float) else x == y
    assert gate.check(encode("/breathless/skip", sign(b"k" * 32, "skip", -2, counter=5)))[2] == -2
    assert gate.check(encode("/breathless/back", sign(b"k" * 32, "back", counter=6)))[:2] == (1, 4)


def _hold_latency_s(show, sent_at, how):
    """From the moment HOLD was sent to the first sample of the arm's stop ramp (one monotonic clock)."""
    assert wait_for(lambda: show.status()["phase"] == "held", 5), (how, show.status()["phase"])
    entry = [e for e in show.runner.log.events if e["event"] == "command" and e.get("command") == "hold"][-1]
    if "hold_latency_ms" not in entry:
        return None
    return show.runner._command_stamp - sent_at + entry["hold_latency_ms"] / 1e3


def within_100_ms(typical, worst, figures):
    """HOLD's goal: every one within 100 ms on a machine with a core to spare; on one that other work
    overloads (the scheduler's delay is not the show's) the typical (median) one still, and none past 1 s."""
    spare = os.getloadavg()[0] < (os.cpu_count() or 1)
    assert typical < 0.1, (figures, os.getloadavg())
    assert worst < (0.1 if spare else 1.0), (figures, os.getloadavg())


def test_after_each_hostile_datagram_hold_from_the_panel_and_from_osc_answers_within_100_ms(show, tmp_path):
    key = load_secret(tmp_path / "osc.secret", create=False)
    to = show.osc.address
    send_command(to, "goto", 4, secret=key)         # a long cue (16 s of stirring)
    send_command(to, "go", secret=key)
    assert wait_for(lambda: show.status()["phase"] == "body", 10)
    worst = []
    for k, d in enumerate([FAR_TIMETAG_BUNDLE, NEGATIVE_SIZE_BUNDLE, BACKTRACKING_PATTERN, WILDCARD]):
        as_attacker(to, [d] * 20)
        for how in ("panel", "osc"):
            assert wait_for(lambda: show.status()["phase"] == "body", 5)
            time.sleep(0.15)
            sent = time.perf_counter()
            if how == "osc":
                send_command(to, "hold")
            else:
                req = urllib.request.Request(show.server.url + "command", method="POST",
                                             data=json.dumps({"name": "hold"}).encode(),
                                             headers={"X-Breathless-Token": show.server.token,
                                                      "Content-Type": "application/json"})
                urllib.request.urlopen(req, timeout=5).read()
            latency = _hold_latency_s(show, sent, how)
            assert latency is not None, "the HOLD found no stream to stop"
            worst.append((latency, k, how))
            send_command(to, "go", secret=key)
    within_100_ms(sorted(worst)[len(worst) // 2][0], max(worst)[0], worst)
    assert show.osc.dropped["bundle"] == 40 and show.osc.dropped["unknown address"] == 40, show.osc.dropped


FUZZER = r"""
import socket, sys, time
datagrams = [bytes.fromhex(line) for line in iter(sys.stdin.readline, "\n")]
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
to = (sys.argv[1], int(sys.argv[2]))
per_s = float(sys.argv[3])
print("ready", flush=True)
passes, t0, sent = 0, time.monotonic(), 0
while True:                                     # paced (no datagram lost to a full socket buffer), again and again
    for d in datagrams:
        s.sendto(d, to)
        sent += 1
        if sent % 25 == 0:
            time.sleep(max(0.0, t0 + sent / per_s - time.monotonic()))
    passes += 1
    print("pass", passes, sent, flush=True)
"""


def fuzz_datagrams(key, n=10000, seed=17):
    """``n`` random and mutated OSC datagrams; the few the gate takes as a real HOLD or STOP (a mutant of
    the HOLD seed that still parses: no secret needed) are left out, so every HOLD timed is the test's."""
    rng = random.Random(seed)
    seeds = HOSTILE + [encode("/breathless/" + n, a) for n, a in
                       (("hold", []), ("skip", [3]), ("state", [9000]), ("goto", sign(key, "goto", 2)))]
    gate, fuzz, real = Gate(key, last_counter=2**62), [], 0
    while len(fuzz) < n:
        if len(fuzz) % 2:
            d = bytearray(rng.choice(seeds))
            for _ in range(rng.randint(1, 6)):
                op = rng.random()
                if op < 0.5 and d:
                    d[rng.randrange(len(d))] = rng.randrange(256)
                elif op < 0.75 and d:
                    del d[rng.randrange(len(d)):]
                else:
                    d[rng.randrange(len(d) + 1):0] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
            d = bytes(d) or b"\0"
        else:
            d = bytes(rng.randrange(256) for _ in range(rng.randint(1, 200)))
        try:
            if gate.check(d)[0] == 1:                       # COMMAND: hold or stop (nothing else verifies)
                real += 1
                continue
        except OscError:
            pass
        fuzz.append(d)
    return fuzz, real


def test_a_fuzz_of_10000_datagrams_leaves_hold_from_the_panel_and_osc_answering_and_memory_flat(show, tmp_path):
    """While a cue plays and the fuzz runs (from uid nobody where the test can become it), HOLD from the
    panel — its HTTP POST and its WebSocket, the control server's real paths — and from OSC brings the arm
    to rest within 100 ms, each time (with a core to spare; on an overloaded machine the typical one, and
    each within 1 s); the show's and the OSC gate's memory stay flat."""
    import threading

    from panel_support import Panel, panel_cookie

    key = load_secret(tmp_path / "osc.secret", create=False)
    to = show.osc.address
    fuzz, real_holds = fuzz_datagrams(key)
    assert len(fuzz) == 10000 and real_holds < 50
    port = show.server.port
    panel = Panel(port, panel_cookie(show.server), origin=f"http://127.0.0.1:{port}")
    assert b" 101 " in panel.head
    pushed = []

    def drain():                                        # the panel reads every push, as the browser does
        try:
            while True:
                pushed.append(panel.recv())
        except (OSError, ValueError):
            pass

    threading.Thread(target=drain, daemon=True).start()

    def rss(pid):
        return int(Path(f"/proc/{pid}/status").read_text().split("VmRSS:")[1].split()[0])   # kB

    def hold(how):
        if how == "osc":
            send_command(to, "hold")
        elif how == "ws":
            panel.send({"name": "hold", "arg": None})
        else:
            req = urllib.request.Request(show.server.url + "command", method="POST",
                                         data=json.dumps({"name": "hold"}).encode(),
                                         headers={"X-Breathless-Token": show.server.token,
                                                  "Content-Type": "application/json"})
            urllib.request.urlopen(req, timeout=5).read()

    send_command(to, "goto", 4, secret=key)             # a long cue (16 s of stirring)
    send_command(to, "go", secret=key)
    assert wait_for(lambda: show.status()["phase"] == "body", 10)
    cmd = ["/usr/bin/python3", "-I", "-c", FUZZER, to[0], str(to[1]), "2000"]
    if NOBODY:
        cmd = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"] + cmd
    fuzzer = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    passes = []
    try:
        fuzzer.stdin.write("".join(d.hex() + "\n" for d in fuzz) + "\n")
        fuzzer.stdin.close()
        assert fuzzer.stdout.readline().strip() == "ready"
        threading.Thread(target=lambda: passes.extend(line.split() for line in fuzzer.stdout), daemon=True).start()
        before, gate_before = rss(os.getpid()), rss(show.osc.pid)
        timed, middle = {"http": [], "ws": [], "osc": []}, None
        end = time.monotonic() + 120
        while time.monotonic() < end and not (passes and min(map(len, timed.values())) >= 3):
            if passes and middle is None:
                middle = rss(os.getpid()), rss(show.osc.pid)        # after the first 10,000
            how = min(timed, key=lambda h: len(timed[h]))
            if show.status()["phase"] != "body":
                send_command(to, "go", secret=key)
                assert wait_for(lambda: show.status()["phase"] == "body", 5), show.status()["phase"]
            time.sleep(0.15)
            sent = time.perf_counter()
            hold(how)
            latency = _hold_latency_s(show, sent, how)
            if latency is not None:     # (None: the HOLD came between two streams, no ramp to time: again)
                timed[how].append(latency)
            assert fuzzer.poll() is None
        assert passes and min(map(len, timed.values())) >= 3, (passes, timed, show.status()["phase"])
    finally:
        fuzzer.kill()
        fuzzer.wait(5)
        panel.s.close()
    sent_total = int(passes[-1][2])
    assert show.status()["playing"] == 4 and show.status()["current"]["number"] == 4   # the fuzz moved nothing
    worst = {how: max(v) for how, v in timed.items()}
    typical = {how: sorted(v)[len(v) // 2] for how, v in timed.items()}
    within_100_ms(max(typical.values()), max(worst.values()), timed)
    assert wait_for(lambda: show.osc.refused >= 0.95 * sent_total, 5), (show.osc.dropped, sent_total)
    ours = ("/breathless/goto", "/breathless/go", "/breathless/hold", "/breathless/state")   # (/state: mutants)
    assert [e for e in show.osc.events if e[0] not in ours] == []      # nothing of the fuzz's was obeyed …
    assert len([e for e in show.osc.events if e[0] == "/breathless/hold"]) == len(timed["osc"])   # … no HOLD either
    print(f"fuzz: {sent_total} datagrams sent, dropped {show.osc.dropped}, delivered {show.osc.delivered}; "
          f"HOLD → ramp, worst ms: " + ", ".join(f"{h} {1e3 * w:.1f}" for h, w in worst.items()) +
          f"; RSS kB show {before}→{middle[0]}→{rss(os.getpid())}, gate {gate_before}→{middle[1]}→{rss(show.osc.pid)}")
    assert any("state" in m for m in pushed)                            # the panel's own stream kept coming
    grown, gate_grown = rss(os.getpid()) - middle[0], rss(show.osc.pid) - middle[1]
    assert grown < 4_000 and rss(os.getpid()) - before < 8_000, (before, middle, rss(os.getpid()))   # kB: flat
    assert gate_grown < 1_000 and rss(show.osc.pid) - gate_before < 4_000
    assert show.osc.proc.poll() is None                                 # the gate never fell over


def test_allow_list_and_where_it_listens():
    got = []
    ctl = OscControl(lambda name, arg: got.append((name, arg)) or {"said": name}, lambda: {}, "127.0.0.1:0",
                     allow="127.0.0.2", secret=b"s" * 32).start()
    try:
        host, port = ctl.address
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:   # sends from 127.0.0.1: not listed
            stranger.sendto(encode("/breathless/hold", []), (host, port))
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as friend:
            friend.bind(("127.0.0.2", 0))                                    # the allowed sender's address
            friend.sendto(encode("/breathless/go", []), (host, port))   # the allowed address, forged: no MAC
            friend.sendto(encode("/breathless/skip", sign(b"s" * 32, "skip", -1)), (host, port))
        assert wait_for(lambda: got, 3) and got == [("skip", -1)]
        assert wait_for(lambda: ctl.dropped["no secret"] == 1, 3)
        assert wait_for(lambda: ctl.dropped["sender not allowed"] == 1, 3)
    finally:
        ctl.close()
    with pytest.raises(UserError, match="--osc-allow"):        # the LAN only with an allow-list
        OscControl(lambda *a: None, lambda: {}, "0.0.0.0:0", secret=b"s" * 32)
    with pytest.raises(UserError, match="--osc-allow 300.1.1.1"):
        parse_allow("192.168.1.30, 300.1.1.1")
    with pytest.raises(UserError, match="--osc-in localhost:x"):
        parse_listen("localhost:x")
    assert parse_listen("53100") == ("127.0.0.1", 53100)


def test_a_secret_file_others_can_read_is_refused(tmp_path):
    f = tmp_path / "osc.secret"
    load_secret(f)
    assert f.stat().st_mode & 0o777 == 0o600 and len(f.read_text().strip()) == 64
    f.chmod(0o644)
    with pytest.raises(UserError, match="chmod 600"):
        load_secret(f)


def test_osc_hold_stops_the_arm_while_the_show_process_holds_its_gil(show, tmp_path):
    """The gate writes the driver's stop stamp itself: the arm ramps to rest though the show's own
    process is stuck in C code holding the GIL (a catastrophic regex, as python-osc's patterns were).

    (The driver streams what it was sent ahead, 0.5 s: the HOLD comes 0.1 s into the stall.)"""
    import math
    import re
    import sys

    key = load_secret(tmp_path / "osc.secret", create=False)
    to = show.osc.address
    send_command(to, "goto", 4, secret=key)
    send_command(to, "go", secret=key)
    assert wait_for(lambda: show.status()["phase"] == "body" and show.runner.robot is not None, 10)
    time.sleep(0.6)                                     # the gate has the stop channel (handed every 0.25 s)
    fastest = math.inf             # the regex's undisturbed speed (a busy moment only slows one try):
    for _ in range(3):             # its time doubles with each "a", so the stall below is at least 1.5 s
        t = time.perf_counter()
        re.match(r"(a+)+$", "a" * 18 + "b")
        fastest = min(fastest, time.perf_counter() - t)
    n = 18 + max(0, math.ceil(math.log2(1.5 / max(fastest, 1e-4))))
    sender = subprocess.Popen([sys.executable, "-I", "-c",
                               "import socket, sys, time\n"
                               "s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)\n"
                               "print('ready', flush=True)\ntime.sleep(0.1)\n"
                               "print(time.perf_counter(), flush=True)\n"
                               "s.sendto(bytes.fromhex(sys.argv[1]), (sys.argv[2], int(sys.argv[3])))\n",
                               encode("/breathless/hold", []).hex(), to[0], str(to[1])],
                              stdout=subprocess.PIPE, text=True)
    assert sender.stdout.readline().strip() == "ready"
    before = float(abs(show.runner.robot.state().qd).max())
    t0 = time.perf_counter()
    re.match(r"(a+)+$", "a" * n + "b")                   # the GIL, held
    stuck = time.perf_counter() - t0
    after = float(abs(show.runner.robot.state().qd).max())   # the driver's own report, at once
    sent = float(sender.stdout.readline())
    sender.wait(5)
    assert before > 0.01 and stuck > sent - t0 + 0.6, (before, stuck, sent - t0)
    assert after < 1e-3, f"the arm still moved ({after:.3f} rad/s) when the show's process woke up"
    latency = _hold_latency_s(show, sent, "osc")
    entry = [e for e in show.runner.log.events if e["event"] == "command" and e.get("command") == "hold"][-1]
    # from the gate's stamp to the first ramp sample: the 100 ms goal with a core to spare; under heavy load
    # (the regex spinning one of two cores) at least before the show's process woke up
    spare = os.getloadavg()[0] < (os.cpu_count() or 1)
    assert entry["hold_latency_ms"] < (100 if spare else (stuck - (sent - t0)) * 1e3), (entry, os.getloadavg())
    assert latency > 0.5                                     # the show itself heard of it only later


def test_osc_send_signs_what_moves_the_arm_and_refuses_bad_input(tmp_path, capsys):
    from breathless_kit.cli import main

    f = tmp_path / "osc.secret"
    load_secret(f)
    got = []
    ctl = OscControl(lambda name, arg: got.append((name, arg)) or {"said": name}, lambda: {}, "127.0.0.1:0",
                     secret=f).start()
    try:
        port = str(ctl.address[1])
        assert main(["osc-send", port, "goto", "3", "--secret", str(f)]) == 0
        assert main(["osc-send", port, "hold"]) == 0
        assert wait_for(lambda: len(got) == 2, 5) and got == [("goto", 3), ("hold", None)]
        for args, why in ((["osc-send", port, "go"], "give --secret FILE"),
                          (["osc-send", port, "hold", "2"], "takes no number"),
                          (["osc-send", "x:y", "go"], "--osc-in x:y"),
                          (["osc-send", port, "go", "--secret", str(tmp_path / "none")], "--secret")):
            assert main(args) == 2
            assert why in capsys.readouterr().err
    finally:
        ctl.close()


def test_a_gate_that_dies_is_replaced_and_osc_hold_answers_again():
    got = []
    ctl = OscControl(lambda name, arg: got.append(name) or {"said": name}, lambda: {}, "127.0.0.1:0",
                     secret=b"s" * 32).start()
    try:
        first = ctl.pid
        os.kill(first, 9)
        assert wait_for(lambda: ctl.pid != first and ctl.proc.poll() is None, 5)
        assert any(e[0] == "gate" and "restarted" in e[2] for e in ctl.events)
        time.sleep(0.3)
        send_command(ctl.address, "hold")
        assert wait_for(lambda: got == ["hold"], 5)
    finally:
        ctl.close()
