"""A file the kit writes for the user gets the user's permissions; the show's own files stay private.

Every write goes through a 0600 temporary file renamed over the target. Before the rename the
file takes what a plain ``open(path, "w")`` would have given it: a new file the umask's
permissions, a file written over the permissions it had (``lint --fix`` on a motif a colleague
reads must not make it unreadable to them). The show's state and recordings pass 0600."""
import os
import stat
import subprocess
import sys
from pathlib import Path

from breathless_kit.core.files import PRIVATE, atomic_path, atomic_write_text
from breathless_kit.motion.motif import load_motif, save_motif
from breathless_kit.show.state import ShowState, save_state

ROOT = Path(__file__).resolve().parents[1]


def mode(p) -> int:
    return stat.S_IMODE(os.stat(p).st_mode)


def plain_open_mode(folder: Path, umask: int) -> int:
    """What ``open(…, "w")`` gives a new file under ``umask``: found by doing it, in a child."""
    probe = folder / "plain.txt"
    subprocess.run([sys.executable, "-c", f"import os; os.umask({umask}); open({str(probe)!r}, 'w').close()"],
                   check=True)
    m = mode(probe)
    probe.unlink()
    return m


def test_a_new_file_gets_what_the_umask_gives_and_a_rewritten_one_keeps_its_mode(tmp_path):
    for umask in (0o022, 0o077, 0o002):
        expected = plain_open_mode(tmp_path, umask)
        out = tmp_path / f"preview-{umask:o}.html"
        run = subprocess.run([sys.executable, "-c",
                              f"import os, sys; os.umask({umask}); from breathless_kit.cli import main; "
                              f"sys.exit(main(['preview', {str(ROOT / 'motifs' / 'stirring.yaml')!r}, '-o', {str(out)!r}]))"],
                             capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
        assert run.returncode == 0, run.stderr
        assert mode(out) == expected, (oct(mode(out)), oct(expected))
    motif = tmp_path / "stirring.yaml"
    motif.write_bytes((ROOT / "motifs" / "stirring.yaml").read_bytes())
    os.chmod(motif, 0o640)
    save_motif(load_motif(motif), motif)                       # what lint --fix does to the file
    assert mode(motif) == 0o640 and load_motif(motif).name == load_motif(ROOT / "motifs" / "stirring.yaml").name
    with atomic_path(tmp_path / "plot.png") as tmp:            # a new file through the other writer
        Path(tmp).write_bytes(b"x")
    assert mode(tmp_path / "plot.png") == 0o666 & ~_current_umask()


def _current_umask() -> int:
    old = os.umask(0o022)
    os.umask(old)
    return old


def test_the_shows_state_is_0600_whatever_it_replaces(tmp_path):
    state = tmp_path / "state.json"
    state.write_text("{}")
    os.chmod(state, 0o644)                                     # an old, readable state file
    save_state(state, ShowState(cue=2))
    assert mode(state) == 0o600
    atomic_write_text(tmp_path / "secret", "x", mode=PRIVATE)
    assert mode(tmp_path / "secret") == 0o600
