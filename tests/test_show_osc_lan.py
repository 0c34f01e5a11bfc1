"""OSC in across a show's network, built of network namespaces (:mod:`lan_support`): the laptop
running ``breathless show … --osc-in LAN_ADDR:PORT --osc-allow QLAB``, the QLab Mac, and a third
machine that forges datagrams with the QLab Mac's source address (a raw socket). The forged GO
moves nothing (it has no secret; a replayed signed one is refused), a forged HOLD is obeyed (so
the forging is real: the allow-list passes it), and ``/breathless/state`` is answered only at the
configured reply address. The README's QLab cues are run as written (the Script cue's shell
command, the console's command line). Skipped, with the reason, where namespaces are not
available (not root)."""
import os
import re
import shlex
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from pythonosc.osc_message import OscMessage
from pythonosc.osc_message_builder import OscMessageBuilder

from breathless_kit.show.osc import load_secret
from breathless_kit.show.osc_gate import encode, sign
from breathless_kit.show.state import load_state, read_log
from lan_support import Lan, LanError, unavailable

ROOT = Path(__file__).resolve().parents[1]
LAPTOP, QLAB, INTRUDER = "192.168.1.20", "192.168.1.30", "192.168.1.66"   # the README's addresses
SHOW = (LAPTOP, 53100)
REPLY_PORT = 53001


@pytest.fixture
def lan():
    why = unavailable()
    if why:
        pytest.skip(why)
    try:
        net = Lan({"laptop": LAPTOP, "qlab": QLAB, "intruder": INTRUDER})
    except LanError as e:
        pytest.skip(f"cannot build network namespaces here: {e}")
    try:
        yield net
    finally:
        net.close()


def env_with_the_kit(**extra):
    """The environment of a shell on these machines: the kit's ``breathless`` on PATH, this checkout first."""
    bin_dir = str(Path(sys.executable).parent)
    return {**os.environ, "PATH": bin_dir + os.pathsep + os.environ.get("PATH", ""), "PYTHONPATH": str(ROOT),
            "SDL_AUDIODRIVER": "dummy", **extra}


class Console:
    """``breathless show …`` (one shell line) on the laptop, commands on its standard input (a pipe)."""

    def __init__(self, lan, line, cwd):
        self.proc = lan.popen("laptop", ["sh", "-c", "exec " + line], cwd=cwd, env=env_with_the_kit(), text=True,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        self.lines: list = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def expect(self, pattern, seconds=120.0, after=0) -> int:
        """The index of the first line from ``after`` on that matches ``pattern`` (waiting up to ``seconds``)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            for k, line in enumerate(self.lines[after:], after):
                if re.search(pattern, line):
                    return k + 1
            if self.proc.poll() is not None and not any(re.search(pattern, x) for x in self.lines[after:]):
                time.sleep(0.2)
                if not any(re.search(pattern, x) for x in self.lines[after:]):
                    break
            time.sleep(0.05)
        raise AssertionError(f"the console never printed {pattern!r}:\n" + "\n".join(self.lines[-30:]))

    def type(self, text):
        self.proc.stdin.write(text)
        self.proc.stdin.flush()

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(10)


def osc(data: bytes):
    """A datagram as python-osc reads it (a second implementation): ``(address, params)``."""
    m = OscMessage(data)
    return m.address, m.params


def plain(address, *args) -> bytes:
    """What a QLab Network cue sends: plain OSC, built by python-osc."""
    b = OscMessageBuilder(address=address)
    for a in args:
        b.add_arg(a)
    return b.build().dgram


def readme_lines():
    text = (ROOT / "README.md").read_text()
    show = re.search(r"^breathless show media/show/workday --robot ur:\S+ --osc-in .*$", text, re.M).group(0)
    script = re.search(r'^do shell script "(.*)"$', text, re.M).group(1)
    return show, script


def test_the_readmes_qlab_cues_run_the_show_across_the_lan(lan, tmp_path):
    show_line, script = readme_lines()
    # the one seam sim/real is the robot string: the arm at 192.168.1.10 is the simulated one here,
    # and the short sample show stands in for the eight-hour one (the same folder layout); else as written
    assert show_line == ("breathless show media/show/workday --robot ur:192.168.1.10 --osc-in 192.168.1.20:53100 "
                         "--osc-allow 192.168.1.30 --osc-reply 192.168.1.30:53001")
    line = show_line.replace("media/show/workday", "media/show/short").replace("ur:192.168.1.10", "sim")
    laptop = tmp_path / "laptop"
    laptop.mkdir()
    (laptop / "media").symlink_to(ROOT / "media")
    console = Console(lan, line, laptop)
    qlab = lan.listen("qlab", REPLY_PORT)
    try:
        at = console.expect(r"^\[waiting\] cue 1/7 Tap to begin")
        assert any(f"OSC in: udp {LAPTOP}:53100" in x for x in console.lines)
        # "Copy the show's secret to the QLab Mac … chmod 600": the QLab Mac's home
        home = tmp_path / "qlab-home"
        (home / "show").mkdir(parents=True)
        secret = home / "show" / "osc.secret"
        shutil.copy(laptop / "out" / "show" / "short" / "osc.secret", secret)
        secret.chmod(0o600)
        kit = home / "breathless-kit" / ".venv" / "bin"
        kit.mkdir(parents=True)
        (kit / "breathless").symlink_to(Path(sys.executable).with_name("breathless"))
        # the Script cue: AppleScript's `do shell script` runs its text with /bin/sh
        assert shlex.split(script)[1:] == ["osc-send", "192.168.1.20:53100", "go", "--secret",
                                           "$HOME/show/osc.secret"]
        r = lan.run("qlab", ["/bin/sh", "-c", script], env=env_with_the_kit(HOME=str(home)),
                    capture_output=True, text=True)
        assert r.returncode == 0 and r.stdout.strip() == "sent /breathless/go to 192.168.1.20:53100", r.stderr
        at = console.expect(r"^\[entry\] cue 1/7 Tap to begin", 20, at)
        # the HOLD Network cue: plain OSC, no secret (at once: cue 1 waits 20 s for its tap, then plays on)
        lan.send("qlab", SHOW, [plain("/breathless/hold")])
        at = console.expect(r"^\[held\] cue 1/7", 20, at)
        # "… goto 12 … likewise": the short show has 7 cues, so the reason comes back to QLab's port
        r = lan.run("qlab", ["/bin/sh", "-c", script.replace(" go ", " goto 12 ")],
                    env=env_with_the_kit(HOME=str(home)), capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        port, source, _, data = qlab.next()
        assert (port, source) == (REPLY_PORT, LAPTOP)
        address, (why,) = osc(data)
        assert address == "/breathless/error" and "cues 1–7" in why
        lan.send("qlab", SHOW, [plain("/breathless/state")])
        address, params = osc(qlab.next()[3])
        assert address == "/breathless/state" and params[:3] == [1, 7, "held"]
        lan.send("qlab", SHOW, [plain("/breathless/stop")])        # the STOP Network cue
        console.expect(r"^show stopped at cue 1 of 7", 30, at)
        assert console.proc.wait(30) == 0
    finally:
        qlab.close()
        console.close()
    log = read_log(laptop / "out" / "show" / "short" / "show.jsonl")
    assert [e["command"] for e in log if e["event"] == "command"] == ["go", "hold", "stop"]
    assert load_state(laptop / "out" / "show" / "short" / "state.json").phase == "stopped"


def test_a_third_machine_forging_the_allowed_address_cannot_start_the_arm(lan, tmp_path):
    state = tmp_path / "show" / "state.json"
    console = Console(lan, shlex.join(["breathless", "show", str(ROOT / "media" / "show" / "short"), "--robot", "sim",
                                       "--osc-in", f"{LAPTOP}:53100", "--osc-allow", QLAB,
                                       "--osc-reply", f"{QLAB}:{REPLY_PORT}", "--state", str(state),
                                       "--no-audio"]), tmp_path)
    qlab = lan.listen("qlab", REPLY_PORT, 9000)
    intruder = lan.listen("intruder", REPLY_PORT, 9000)
    try:
        at = console.expect(r"^\[waiting\] cue 1/7 Tap to begin")
        key = load_secret(state.with_name("osc.secret"), create=False)
        as_qlab = (QLAB, 9000)
        # the intruder has no secret: unsigned, a guessed secret, another command's MAC — forged from QLab
        lan.forge("intruder", as_qlab, SHOW, [encode("/breathless/goto", [2]), encode("/breathless/go", []),
                                             encode("/breathless/go", sign(b"a guess at the secret", "go")),
                                             encode("/breathless/go", sign(key, "back")[-2:])])
        lan.send("intruder", SHOW, [encode("/breathless/go", []), encode("/breathless/state", [9000])])
        lan.forge("intruder", as_qlab, SHOW, [encode("/breathless/state", [9000])])   # a reply port claimed
        port, source, _, data = qlab.next()                          # the forged /state got past the allow-list …
        assert (port, source) == (REPLY_PORT, LAPTOP)                # … and was answered at the configured address
        assert osc(data)[0] == "/breathless/state" and osc(data)[1][:3] == [1, 7, "waiting"]
        assert qlab.all(0.5) == [] and intruder.all() == []           # not at the claimed port, never the intruder
        assert not [x for x in console.lines[at:] if x.startswith("[")]   # the show still waits: nothing moved
        # QLab's signed GO (the operator's): the arm starts
        go = encode("/breathless/go", sign(key, "go"))
        lan.send("qlab", SHOW, [go])
        at = console.expect(r"^\[entry\] cue 1/7", 20, at)
        # a forged HOLD is obeyed (it needs no secret: a stranger may stop the arm, never start it)
        lan.forge("intruder", as_qlab, SHOW, [encode("/breathless/hold", [])])
        at = console.expect(r"^\[held\] cue 1/7", 20, at)
        # the GO the intruder overheard, replayed with QLab's address: refused (its counter was used)
        lan.forge("intruder", as_qlab, SHOW, [go, go])
        time.sleep(1.0)
        lan.send("qlab", SHOW, [encode("/breathless/state", [])])
        address, params = osc(qlab.next()[3])
        assert address == "/breathless/state" and params[:3] == [1, 7, "held"]
        assert not [x for x in console.lines[at:] if x.startswith("[")]
        console.type("stop\n")
        console.expect(r"^show stopped at cue 1 of 7", 30, at)
        assert console.proc.wait(30) == 0
        assert intruder.all() == []
    finally:
        qlab.close()
        intruder.close()
        console.close()
    log = read_log(state.with_name("show.jsonl"))
    assert [e["command"] for e in log if e["event"] == "command"] == ["go", "hold", "stop"]
    assert [e["cue"] for e in log if e["event"] == "cue_start"] == [0]     # one cue started: by the signed GO
