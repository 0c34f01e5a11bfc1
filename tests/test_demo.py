"""``run_demo``: the gallery of a motif folder, and the hook for other areas' sections."""
import io
import re
import sys
import types
from pathlib import Path

import pytest

from breathless_kit import cli
from breathless_kit import demo
from breathless_kit.core.errors import MotifError
from breathless_kit.motion.motif import parse_motif, save_motif
from preview_support import page_commands


def _motifs(folder: Path):
    for name, amp in (("sway", 0.2), ("nod", 0.1)):
        save_motif(parse_motif({"name": name, "description": f"a short {name}", "duration": 3,
                                "joints": {"elbow": {"offset": 1.5, "terms": [{"amp": amp, "freq": 0.5}]}}},
                               source=name), folder / f"{name}.yaml")
    return folder


@pytest.fixture
def section_module():
    module = types.ModuleType("demo_section_for_test")

    def demo_section(out_dir, motifs):
        (out_dir / "extra.txt").write_text(",".join(sorted(motifs)))
        return "<h2>extra section</h2><a href='extra.txt'>names</a>"

    def broken(out_dir, motifs):
        raise RuntimeError("this section broke")

    def out_dir_only(out_dir):
        return f"<p>only {out_dir.name}</p>"

    module.demo_section, module.broken, module.out_dir_only = demo_section, broken, out_dir_only
    sys.modules[module.__name__] = module
    yield module.__name__
    del sys.modules[module.__name__]


def test_gallery_links_a_preview_and_a_plot_per_motif(tmp_path, section_module):
    folder = _motifs(tmp_path / "motifs")
    bar = io.StringIO()
    index = demo.run_demo(folder, tmp_path / "out", sections=[
        f"{section_module}:demo_section", f"{section_module}:broken", f"{section_module}:out_dir_only"], progress=bar)
    shown = bar.getvalue()        # the progress bar: one step per motif and per section
    assert "demo: motif nod: 1/5 |" in shown and re.search(r"demo: done: 5/5 \|#{10}\| \d\d:\d\d\s*$", shown)
    assert index == tmp_path / "out" / "index.html"
    page = index.read_text()
    links = set(re.findall(r'(?:href|src)="([^"]+)"', page))
    assert links >= {"sway/preview.html", "sway/joints.png", "nod/preview.html", "nod/joints.png"}
    for link in links:
        assert (index.parent / link).stat().st_size > 1000, link
    assert (index.parent / "sway" / "joints.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    preview = (index.parent / "nod" / "preview.html").read_text()
    kinds = [c["type"] for c in page_commands(preview)]
    assert kinds[-1] == "set_animation" and kinds.count("set_object") > 20
    (anim,) = [c for c in page_commands(preview) if c["type"] == "set_animation"]
    assert len(anim["animations"][0]["clip"]["tracks"][0]["keys"]) == 3 * 30 + 1  # 3 s at 30 fps
    assert "a short sway" in page and "green" in page
    # Sections: added in order; a broken one says so.
    assert "<h2>extra section</h2>" in page and (index.parent / "extra.txt").read_text() == "nod,sway"
    assert "this section broke" in page
    assert "<p>only out</p>" in page  # a section without a motifs parameter gets out_dir only
    body = page.split("<h1>", 1)[1]          # (the first line above it names the failed section too)
    assert body.index("extra section") < body.index("this section broke") < body.index("only out")


def test_bad_motif_folder_is_a_user_error(tmp_path, capsys):
    folder = _motifs(tmp_path / "motifs")
    (folder / "oops.yaml").write_text("name: oops\nduration: -3\njoints: {}\n")
    with pytest.raises(MotifError, match="oops.yaml: duration"):
        demo.run_demo(folder, tmp_path / "out")
    assert cli.main(["demo", "--motifs", str(folder), "-o", str(tmp_path / "out")]) == 2
    assert "oops.yaml" in capsys.readouterr().err
    assert not (tmp_path / "out" / "index.html").exists()


def test_a_failed_section_fails_the_demo_and_its_first_line_says_so(tmp_path, section_module, monkeypatch, capsys):
    folder = _motifs(tmp_path / "motifs")
    module = sys.modules[section_module]
    module.reports_failure = lambda out_dir: ("<p>two cues of seven</p>", "the rehearsal completed 2 of 7 cues")
    monkeypatch.setattr(demo, "DEMO_SECTIONS", [f"{section_module}:demo_section", f"{section_module}:reports_failure",
                                                f"{section_module}:broken"])
    assert cli.main(["demo", "--motifs", str(folder), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert f"section {section_module}:reports_failure failed: the rehearsal completed 2 of 7 cues" in err
    assert f"section {section_module}:broken failed: this section broke" in err
    body = (tmp_path / "out" / "index.html").read_text().split("<body>", 1)[1].strip()
    first = body.splitlines()[0]
    assert first.startswith('<p id="verdict" class="error">FAILED: 2 of 3 section(s)') and "broken" in first
    # everything passing: exit 0 and the first line says so
    monkeypatch.setattr(demo, "DEMO_SECTIONS", [f"{section_module}:demo_section"])
    assert cli.main(["demo", "--motifs", str(folder), "-o", str(tmp_path / "ok")]) == 0
    assert "everything passed" in capsys.readouterr().out
    body = (tmp_path / "ok" / "index.html").read_text().split("<body>", 1)[1].strip()
    assert body.splitlines()[0] == '<p id="verdict" class="green">Everything passed: 2 motifs and 1 section(s).</p>'


def test_breathless_demo_from_another_folder_finds_the_kits_sample_library(tmp_path, monkeypatch):
    """A user in their home folder (no motifs/ there): the demo takes the library of the clone the kit
    was installed from (``make setup``: editable) and says so; motifs/ here wins when there is one."""
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.chdir(home)
    repo_motifs = Path(__file__).resolve().parents[1] / "motifs"
    folder, whose = demo.demo_motifs()
    assert folder.resolve() == repo_motifs.resolve() and "sample library" in whose
    _motifs(home / "motifs")
    assert demo.demo_motifs() == (Path("motifs"), "motifs: motifs/ in this folder")


def test_breathless_demo_without_any_library_says_what_to_do(tmp_path, monkeypatch, capsys, section_module):
    """Installed without its source folder (a wheel: no library beside the package) and no motifs/ here:
    exit 2 and one line saying what to run; with a clone's library the same command writes the gallery."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(demo, "KIT_ROOT", tmp_path / "site-packages")
    assert cli.main(["demo"]) == 2
    err = capsys.readouterr().err
    assert "no motifs/ folder in" in err and "--motifs FOLDER" in err and "make demo" in err
    assert "Traceback" not in err and "robot." not in err
    assert cli.main(["demo", "--motifs", "nowhere"]) == 2
    assert "--motifs nowhere: no such folder" in capsys.readouterr().err
    clone = tmp_path / "clone"
    _motifs((clone / "motifs").mkdir(parents=True) or clone / "motifs")
    monkeypatch.setattr(demo, "KIT_ROOT", clone)
    monkeypatch.setattr(demo, "DEMO_SECTIONS", [f"{section_module}:demo_section"])
    assert cli.main(["demo", "-o", "out/demo"]) == 0
    out = capsys.readouterr().out
    assert f"motifs: the kit's sample library ({clone / 'motifs'})" in out and "everything passed" in out
    page = (tmp_path / "out" / "demo" / "index.html").read_text()
    assert "nod/preview.html" in page and "sway/preview.html" in page
