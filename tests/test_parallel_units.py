"""What lets `make test` run its files on two workers (tests/conftest.py): a test file's loopback
addresses are its own. Emulators and fake controllers listen on fixed ports (RTDE's 30004, the
dashboard's 29999, …) of a 127.0.0.x address chosen per file, and a file that expects nothing
there ("nothing listening") takes one nobody listens on; two files with one address would meet
when they run side by side. 127.0.0.1 (the servers on free ports) is everyone's."""
import re
from pathlib import Path

TESTS = Path(__file__).resolve().parent
ADDRESS = re.compile(r"(?<![\d.])127\.0\.0\.(\d{1,3})(?![\d.])")


def addresses_by_file(folder: Path) -> dict:
    found: dict = {}
    for path in sorted(p for p in folder.glob("*.py") if p.name != Path(__file__).name):   # (not this one's examples)
        for m in ADDRESS.finditer(path.read_text(encoding="utf-8")):
            if m.group(1) != "1" and int(m.group(1)) < 256:
                found.setdefault(f"127.0.0.{m.group(1)}", set()).add(path.name)
    return found


def test_no_two_test_files_share_a_loopback_address():
    shared = {a: sorted(files) for a, files in addresses_by_file(TESTS).items() if len(files) > 1}
    assert not shared, f"give each file addresses of its own (they run side by side): {shared}"


def test_the_scan_finds_a_shared_address(tmp_path):
    (tmp_path / "test_a.py").write_text('start_emulator("127.0.0.61")\nprobe("127.0.0.1")\n')
    (tmp_path / "test_b.py").write_text('connect("ur:127.0.0.61")  # and 127.0.0.300, 127.0.0.610\n')
    (tmp_path / "test_c.py").write_text('x = "127.0.0.62"\n')
    assert addresses_by_file(tmp_path) == {"127.0.0.61": {"test_a.py", "test_b.py"}, "127.0.0.62": {"test_c.py"}}
