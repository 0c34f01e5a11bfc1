"""The show's control server under attack, as issue 17 found it: a crowd of idle connections (from uid
``nobody`` where the test can become it) under the common 1024-descriptor limit, a DNS-rebinding page,
a cross-site POST, a replayed ticket; and the files the show writes."""
import json
import os
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from breathless_kit.arm.controller import DT
from breathless_kit.core.errors import UserError
from breathless_kit.core.files import atomic_write_text, private_folder
from breathless_kit.show.display import MAX_CONNECTIONS, MAX_HEAD, READ_TIMEOUT_S, WORKERS, CueDisplay
from breathless_kit.show.state import ShowLog, ShowState, save_state
from panel_support import Panel

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "media" / "show" / "short"

SHOW = r"""
import json, resource, sys
resource.setrlimit(resource.RLIMIT_NOFILE, (1024, 1024))        # the common soft limit
from breathless_kit.show.live import open_show
show = open_show(sys.argv[1], state=sys.argv[2], audio=False, realtime=True, wait=False, via="loopback")
print(json.dumps({"url": show.server.url, "token": show.server.token}), flush=True)
show.cue(2)
sys.stdin.readline()
show.close()
print("closed", flush=True)
"""

CROWD = r"""
import selectors, socket, sys, time
port, n, first = int(sys.argv[1]), int(sys.argv[2]), sys.argv[4].encode()
sel = selectors.DefaultSelector()
opened = 0
def connect():
    global opened
    s = socket.socket()
    s.setblocking(False)
    s.connect_ex(("127.0.0.1", port))
    sel.register(s, selectors.EVENT_WRITE if first else selectors.EVENT_READ)
    opened += 1
for _ in range(n):
    connect()
print("ready", opened, flush=True)
end = time.monotonic() + float(sys.argv[3])
while time.monotonic() < end:                  # idle, and back at once whenever the server closes one
    for key, mask in sel.select(0.05):
        if mask & selectors.EVENT_WRITE:       # connected: a request begun, never ended
            try:
                key.fileobj.send(first)
                sel.modify(key.fileobj, selectors.EVENT_READ)
                continue
            except OSError:
                pass
        sel.unregister(key.fileobj)
        key.fileobj.close()
        connect()
print("opened", opened, flush=True)
"""
CROWDS = {"silent": "", "dribbling": "GET / HTTP/1.1\r\n"}
"""A crowd that says nothing (the kernel keeps it: TCP_DEFER_ACCEPT) and one whose requests never end
(the waiting room turns it over)."""


def nobody(cmd):
    if os.getuid() == 0 and subprocess.run(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "true"],
                                           capture_output=True).returncode == 0:
        return ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"] + cmd
    return cmd


def get(url, timeout=5.0, **headers):
    return urllib.request.urlopen(urllib.request.Request(url, headers=headers), timeout=timeout)


def post(url, name, timeout=5.0, **headers):
    req = urllib.request.Request(url + "command", data=json.dumps({"name": name}).encode(), method="POST",
                                 headers={"Content-Type": "application/json", **headers})
    return json.loads(urllib.request.urlopen(req, timeout=timeout).read())


def wait_for(cond, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            if cond():
                return True
        except OSError:
            pass
        time.sleep(0.02)
    return False


@pytest.mark.parametrize("kind", CROWDS)
def test_1100_idle_connections_under_ulimit_1024_leave_hold_answering_and_the_cue_ends_by_its_ramp(tmp_path, kind):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "CI": ""}
    show = subprocess.Popen([sys.executable, "-c", SHOW, str(SHORT), str(tmp_path / "state.json")], env=env,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    crowd = None
    try:
        info = json.loads(show.stdout.readline())
        url, token = info["url"], info["token"]
        port = int(url.rsplit(":", 1)[1].strip("/"))

        def state():
            return json.loads(get(url + "state").read())

        assert wait_for(lambda: state()["phase"] == "body", 20)
        crowd = subprocess.Popen(nobody(["/usr/bin/python3", "-I", "-c", CROWD, str(port), "1100", "20", CROWDS[kind]]),
                                 stdout=subprocess.PIPE, text=True)
        assert crowd.stdout.readline().split() == ["ready", "1100"]
        time.sleep(1.0)
        fds = len(os.listdir(f"/proc/{show.pid}/fd"))
        assert fds < 1024 - 100, f"the show holds {fds} descriptors under the crowd"
        t0 = time.monotonic()
        said = post(url, "hold", **{"X-Breathless-Token": token})["said"]
        took = time.monotonic() - t0
        assert said.startswith("HOLD") and took < 1.0, (said, took)
        assert wait_for(lambda: state()["phase"] == "held", 5) and state()["arm_speed"] == 0.0
        assert post(url, "go", **{"X-Breathless-Token": token})["said"].startswith("GO")
        assert wait_for(lambda: state()["phase"] == "body", 5)
        assert post(url, "stop", **{"X-Breathless-Token": token})["said"].startswith("STOP")
        assert wait_for(lambda: state()["phase"] == "stopped" and state()["playing"] is None, 5)
        assert state()["arm_speed"] == 0.0
        crowd.kill()
        crowd.wait(5)
        show.stdin.write("\n")
        show.stdin.flush()
        assert show.stdout.readline().strip() == "closed"
        assert show.wait(30) == 0
    finally:
        for p in (crowd, show):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait(5)
    log = [json.loads(line) for line in (tmp_path / "show.jsonl").read_text().splitlines()]
    events = [e["event"] for e in log]
    assert "state_save_failed" not in events and "live_error" not in events, events
    ramps = [e for e in log if e["event"] == "command" and e["command"] in ("hold", "stop")]
    assert [e["command"] for e in ramps] == ["hold", "stop"] and all("hold_latency_ms" in e for e in ramps), ramps


def test_one_time_ticket_becomes_an_httponly_strict_cookie_and_strangers_are_refused():
    got = []
    with CueDisplay(lambda: {"phase": "ready"}, command=lambda n, a: got.append(n) or {"said": n}) as d:
        src = d.browser_url("control", via="loopback")
        assert d.token not in src and "ticket=" in src
        first = get(src)
        cookie = first.headers["Set-Cookie"]
        assert f"breathless_{d.port}={d.token}" in cookie and "HttpOnly" in cookie and "SameSite=Strict" in cookie
        again = get(src)                                              # the ticket is spent
        assert again.headers.get("Set-Cookie") is None and "was used already" in again.read().decode()
        jar = f"breathless_{d.port}={d.token}"
        assert post(d.url, "hold", Cookie=jar)["said"] == "hold"      # the page's own POST
        with pytest.raises(urllib.error.HTTPError) as e:              # no cookie, no token
            post(d.url, "go")
        assert e.value.code == 403
        with pytest.raises(urllib.error.HTTPError) as e:              # another site's page, with the cookie
            post(d.url, "go", Cookie=jar, Origin="http://evil.example")
        assert e.value.code == 403
        with pytest.raises(urllib.error.HTTPError) as e:              # DNS rebinding: the page's own name
            get(d.url + "state", Host=f"rebind.evil.example:{d.port}")
        assert e.value.code == 421 and d.refused_hosts == 1
        assert json.loads(get(d.url + "state", Host=f"localhost:{d.port}").read())["phase"] == "ready"
        assert got == ["hold"]
        # a JupyterHub's name, seen through jupyter-server-proxy: learnt from the page that brought a ticket
        with pytest.raises(urllib.error.HTTPError) as e:
            get(d.url + "state", Host="hub.example.org")
        assert e.value.code == 421
        with pytest.raises(urllib.error.HTTPError):                  # a spent ticket teaches nothing
            get(src, Host="hub.example.org")
        assert get(d.browser_url("line", via="loopback", cue=1), Host="hub.example.org").headers["Set-Cookie"]
        assert json.loads(get(d.url + "state", Host="hub.example.org").read())["phase"] == "ready"


def test_the_push_stream_sends_each_change_at_once():
    status = {"phase": "body", "n": 0}
    with CueDisplay(lambda: dict(status)) as d:
        s = socket.create_connection(("127.0.0.1", d.port), timeout=5)
        s.sendall(f"GET /events HTTP/1.1\r\nHost: 127.0.0.1:{d.port}\r\n\r\n".encode())
        data = b""
        while b"data: " not in data:
            data += s.recv(4096)
        assert b"text/event-stream" in data and b'"n": 0' in data
        status.update(phase="held", n=1)
        t0 = time.monotonic()
        d.notify()
        data = b""
        while b'"n": 1' not in data:
            data += s.recv(4096)
        assert time.monotonic() - t0 < 0.5 and b'"phase": "held"' in data
        s.close()


def dribbler(port, first=b"GET /state HTTP/1.1\r\n"):
    s = socket.create_connection(("127.0.0.1", port), timeout=5)
    s.sendall(first)
    return s


def closed_by_server(s, seconds):
    """The server closed ``s`` within ``seconds`` (it reads b"" or a reset), answering at most an error."""
    s.settimeout(seconds)
    try:
        while s.recv(4096):
            pass
    except TimeoutError:
        return False
    except OSError:
        pass
    return True


def test_the_waiting_room_holds_at_most_max_connections_and_the_oldest_makes_room():
    with CueDisplay(lambda: {"n": 1}) as d:
        crowd = [dribbler(d.port) for _ in range(MAX_CONNECTIONS + 20)]      # heads begun, never ended
        t0 = time.monotonic()
        while d.evicted < 20 and time.monotonic() - t0 < 5:
            time.sleep(0.01)
        assert d.evicted == 20, d.evicted
        assert [closed_by_server(c, 0.5) for c in crowd[:20]] == [True] * 20    # the oldest twenty
        assert json.loads(get(d.url + "state").read())["n"] == 1                # evicts one more
        assert d.evicted == 21 and closed_by_server(crowd[20], 0.5)
        for c in crowd:
            c.close()


def test_dribbling_connections_hold_no_worker_and_are_closed_by_the_deadline_from_their_arrival():
    """Per-read timeouts let a byte every second hold a worker for ever; here each request has
    READ_TIMEOUT_S from its arrival to be whole, and none holds a worker while it dribbles."""
    with CueDisplay(lambda: {"n": 1}) as d:
        slow = [dribbler(d.port) for _ in range(2 * WORKERS)]
        t0 = time.monotonic()
        took, ended = [], {}
        while len(ended) < len(slow) and time.monotonic() - t0 < READ_TIMEOUT_S + 3:
            for k, c in enumerate(slow):
                if k not in ended:
                    try:
                        c.sendall(b"X")
                    except OSError:
                        ended[k] = time.monotonic() - t0
            t = time.monotonic()
            assert json.loads(get(d.url + "state").read())["n"] == 1
            took.append(time.monotonic() - t)
            time.sleep(0.2)
        assert len(ended) == len(slow), f"still open after {READ_TIMEOUT_S + 3} s: {len(slow) - len(ended)}"
        assert all(READ_TIMEOUT_S - 0.1 < e < READ_TIMEOUT_S + 2.0 for e in ended.values()), ended
        assert max(took) < 1.0, took      # blocked workers would hold each GET until a dribbler's end


def test_a_request_whose_body_comes_later_is_answered_and_an_endless_head_is_refused():
    got = []
    with CueDisplay(lambda: {"n": 1}, command=lambda n, a: got.append(n) or {"said": n}) as d:
        body = json.dumps({"name": "hold"}).encode()
        s = dribbler(d.port, (f"POST /command HTTP/1.1\r\nHost: 127.0.0.1:{d.port}\r\n"
                              f"X-Breathless-Token: {d.token}\r\nContent-Type: application/json\r\n"
                              f"Content-Length: {len(body)}\r\n\r\n").encode())
        time.sleep(0.3)
        assert got == []                                     # the head alone: the room waits for the body
        s.sendall(body)
        reply = b""
        while b"said" not in reply:
            more = s.recv(4096)
            assert more, reply
            reply += more
        assert reply.startswith(b"HTTP/1.0 200") and got == ["hold"]
        s.close()
        s = dribbler(d.port, b"GET /state HTTP/1.1\r\n" + b"X-Padding: " + b"x" * (MAX_HEAD + 10))
        s.settimeout(5)
        assert s.recv(4096).startswith(b"HTTP/1.1 431") and closed_by_server(s, 2)
        assert json.loads(get(d.url + "state").read())["n"] == 1


def test_state_folder_0700_files_0600_and_no_fixed_tmp_name_is_followed(tmp_path):
    folder = private_folder(tmp_path / "live")
    assert folder.stat().st_mode & 0o777 == 0o700
    victim = tmp_path / "victim.txt"
    victim.write_text("keep me")
    (folder / ".state.json.tmp").symlink_to(victim)                 # the old fixed name, planted
    save_state(folder / "state.json", ShowState(cue=3))
    assert victim.read_text() == "keep me" and json.loads((folder / "state.json").read_text())["cue"] == 3
    assert (folder / "state.json").stat().st_mode & 0o777 == 0o600
    log = ShowLog(folder / "show.jsonl")
    log.write("hello")
    log.close()
    assert (folder / "show.jsonl").stat().st_mode & 0o777 == 0o600
    (folder / "evil.jsonl").symlink_to(victim)
    with pytest.raises(OSError):
        ShowLog(folder / "evil.jsonl")                              # a log is never written through a symlink
    atomic_write_text(folder / "a.txt", "x")
    assert sorted(p.name for p in folder.iterdir()) == [".state.json.tmp", "a.txt", "evil.jsonl", "show.jsonl",
                                                        "state.json"]
    (tmp_path / "open").mkdir(mode=0o755)
    (tmp_path / "open").chmod(0o755)
    assert private_folder(tmp_path / "open").stat().st_mode & 0o777 == 0o700
    with pytest.raises(UserError, match="not a folder of its own"):
        (tmp_path / "link").symlink_to(tmp_path / "open")
        private_folder(tmp_path / "link")


def test_a_failed_state_save_holds_the_arm_by_its_ramp(tmp_path, monkeypatch):
    from breathless_kit.show import runner as runner_module
    from breathless_kit.show.live import open_show

    live = open_show(SHORT, state=tmp_path / "state.json", audio=False, realtime=True, wait=False, via="loopback")
    try:
        live.cue(2)
        assert wait_for(lambda: live.status()["phase"] == "body", 20)
        time.sleep(0.3)
        real = runner_module.save_state

        def full_disk(*a, **k):
            raise OSError(24, "Too many open files", str(tmp_path / "state.json"))

        monkeypatch.setattr(runner_module, "save_state", full_disk)
        assert wait_for(lambda: live.status()["phase"] == "held", 5), live.status()
        assert live.status()["arm_speed"] == 0.0 and live.status()["error"] is None
        monkeypatch.setattr(runner_module, "save_state", real)
        live.press("go")
        assert wait_for(lambda: live.status()["phase"] == "body", 5)
        events = [e for e in live.runner.log.events if e["event"] in ("state_save_failed", "state_saved_again")]
        assert [e["event"] for e in events][:2] == ["state_save_failed", "state_saved_again"]
        assert "Too many open files" in events[0]["message"]
        held = [e for e in live.runner.log.events if e["event"] == "command" and e["command"] == "hold"]
        assert held and "hold_latency_ms" in held[0]                # stopped by the ramp, not cut
    finally:
        live.close()


def test_an_exception_inside_a_stream_ramps_to_rest_and_keeps_the_driver_in_step():
    from breathless_kit.robot import connect

    robot = connect("sim", realtime=True)          # the driver process, paced to the wall clock
    try:
        q0 = robot.state().q.copy()
        t = np.arange(0, 3.0, DT)
        q = q0 + 0.2 * (1 - np.cos(np.pi * t / 3.0))[:, None] * np.array([1, 0, 0, 0, 0, 0])   # 0 → 0.4 rad

        def boom(i, _t, _q):
            if i >= 600:
                raise RuntimeError("the saver failed")

        with pytest.raises(RuntimeError, match="the saver failed"):
            robot.play(t, q, on_sample=boom)
        assert wait_for(lambda: float(np.abs(robot.state().qd).max()) < 1e-6, 2)
        assert robot.hold_latency_s is not None and robot.hold_latency_s < 0.1   # the ramp, at once
        here = robot.state().q.copy()
        assert 0.01 < here[0] - q0[0] < 0.35                          # it had moved, and stopped on the way
        stats = robot.move_to(q0)                                    # the channel is in step: this answers
        assert stats.samples_sent > 0 and np.abs(robot.state().q - q0).max() < 1e-3
    finally:
        robot.close()


def test_a_teach_recording_changed_in_the_state_folder_is_linted_again_and_refused(tmp_path):
    from breathless_kit.show.compile import compile_show
    from breathless_kit.show.sections import CuePlayer

    show = compile_show(SHORT)
    plan = next(p for p in show.plans if p.cue.kind == "teach")
    log = ShowLog()
    player = CuePlayer(show, robot=lambda: None, clock=None, saver=lambda: None, log=log, audio=None,
                       lighting=None, stop=None, after_stop=lambda: None, recordings=tmp_path / "state.json")
    path = player._rec_path(plan)
    q = np.zeros((2000, 6)) + np.array([0, -1.57, 1.57, -1.57, -1.57, 0])
    t = np.arange(len(q)) / show.rate
    with open(path, "wb") as f:
        np.save(f, np.column_stack([t, q]))
    assert player._recording(plan) is not None                     # a still pose: fine
    q[1000:, 0] += 2.5                                              # swapped for a jump of the base
    with open(path, "wb") as f:
        np.save(f, np.column_stack([t, q]))
    with pytest.raises(UserError, match="does not pass the lint"):
        player._recording(plan)
    assert log.events[-1]["event"] == "teach_refused"
    path.write_bytes(b"\x93NUMPY pickled")                          # not even an array
    with pytest.raises(UserError, match="not a teach recording"):
        player._recording(plan)


SHOW_EXHAUSTED = r"""
import json, os, resource, sys
resource.setrlimit(resource.RLIMIT_NOFILE, (1024, 1024))
from breathless_kit.show.live import open_show
show = open_show(sys.argv[1], state=sys.argv[2], audio=False, realtime=True, wait=False, via="loopback")
src = show.server.browser_url("control", via="loopback")
print(json.dumps({"url": show.server.url, "src": src, "token": show.server.token}), flush=True)
show.cue(2)
sys.stdin.readline()                       # "exhaust": every descriptor taken, as a leak elsewhere would
held = []
try:
    while True:
        held.append(os.open("/dev/null", os.O_RDONLY))
except OSError as e:
    print("exhausted", e.errno, flush=True)
sys.stdin.readline()                       # "release"
for fd in held:
    os.close(fd)
print("released", flush=True)
sys.stdin.readline()
show.close()
print("closed", flush=True)
"""


def test_the_panels_own_connection_holds_the_arm_when_the_show_has_no_descriptor_left(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "CI": ""}
    show = subprocess.Popen([sys.executable, "-c", SHOW_EXHAUSTED, str(SHORT), str(tmp_path / "state.json")],
                            env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        info = json.loads(show.stdout.readline())
        port = int(info["url"].rsplit(":", 1)[1].strip("/"))
        page = get(info["src"])                                     # the iframe's load: ticket → cookie
        cookie = page.headers["Set-Cookie"].split(";")[0]
        stranger = Panel(port, cookie, origin="http://evil.example")   # not from another site's page
        assert b" 403 " in stranger.head.split(b"\r\n")[0]
        stranger.s.close()
        panel = Panel(port, cookie, origin=f"http://127.0.0.1:{port}")
        assert b" 101 " in panel.head
        panel.until(lambda s: s["phase"] == "body", 20)
        show.stdin.write("exhaust\n")
        show.stdin.flush()
        assert show.stdout.readline().split()[0] == "exhausted"
        with pytest.raises(OSError):                                # no new connection is served now
            get(info["url"] + "state", timeout=1.0).read()
        panel.send({"name": "hold", "arg": None})               # on the open connection: no descriptor needed
        t0 = time.monotonic()
        reply, seen = panel.recv(), []
        while "said" not in reply:
            seen.append(reply["state"]["phase"])
            reply = panel.recv()
        assert reply["said"].startswith("HOLD") and time.monotonic() - t0 < 1.0, reply
        # (the first save that failed held the arm already, by its ramp: either way it comes to rest)
        if reply["state"]["phase"] != "held":
            panel.until(lambda s: s["phase"] == "held", 5)
        assert panel.until(lambda s: s["arm_speed"] == 0.0, 5)["phase"] == "held"
        show.stdin.write("release\n")
        show.stdin.flush()
        assert show.stdout.readline().strip() == "released"
        panel.send({"name": "go", "arg": None})
        panel.until(lambda s: s["phase"] == "body", 5)
        time.sleep(0.3)
        panel.send({"name": "hold", "arg": None})                 # the panel's HOLD, by the ramp
        panel.until(lambda s: s["phase"] == "held" and s["arm_speed"] == 0.0, 5)
        panel.send({"name": "stop", "arg": None})
        panel.until(lambda s: s["phase"] == "stopped", 5)
        show.stdin.write("\n")
        show.stdin.flush()
        assert show.stdout.readline().strip() == "closed" and show.wait(30) == 0
    finally:
        if show.poll() is None:
            show.kill()
            show.wait(5)
    log = [json.loads(line) for line in (tmp_path / "show.jsonl").read_text().splitlines()]
    failed = [e for e in log if e["event"] == "state_save_failed"]
    assert failed and "Too many open files" in failed[0]["message"]   # logged, not raised out of the stream
    assert "live_error" not in [e["event"] for e in log]
    hold = [e for e in log if e["event"] == "command" and e["command"] == "hold" and "hold_latency_ms" in e]
    assert len(hold) >= 2                                  # the failed save's hold and the panel's: both ramps
