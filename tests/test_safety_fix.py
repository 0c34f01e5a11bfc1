"""`breathless lint MOTIF --fix -o FIXED.yaml`: the smallest uniform time stretch that passes."""
import json

import pytest

from breathless_kit.cli import main
from breathless_kit.motif import load_motif, save_motif
from breathless_kit.safety import lint_motif
from breathless_kit.safety.fix import fix_motif


@pytest.fixture
def fast(tmp_path):
    m = load_motif("motifs/wall_painting.yaml").variant(speed=3.0, name="fast")
    assert not lint_motif(m).ok
    return save_motif(m, tmp_path / "fast.yaml")


def test_fix_is_the_smallest_stretch(fast):
    m = load_motif(fast)
    r = fix_motif(m)
    assert r.report.ok and r.stretch > 1
    assert not lint_motif(m.variant(speed=1 / (r.stretch * 0.99))).ok  # 1 % less would not pass
    assert r.motif.duration == pytest.approx(m.duration * r.stretch)


def test_cli_fix_writes_a_motif_that_lints_clean(fast, tmp_path, capsys):
    out = tmp_path / "fixed.yaml"
    assert main(["lint", str(fast), "--fix", "-o", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["stretch"] > 1 and "time stretch" in info["change"]
    assert main(["lint", str(out)]) == 0
    assert main(["lint", str(fast), "--fix"]) == 2  # -o is required
