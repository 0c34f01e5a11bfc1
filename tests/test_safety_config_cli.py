"""``--safety`` as a user gives it to the CLI: each wrong value is told what it really is (a name that
is neither shipped nor a file, a file that cannot be read, is no YAML, holds no mapping or no safety
configuration), naming the file and the field; exit 2, no traceback. A file of any name is a file."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from breathless_kit.arm.safety_config import shipped_safety_configs

ROOT = Path(__file__).resolve().parents[1]
MOTIF = ROOT / "motifs" / "waving.yaml"
VALID = ("safety:\n  name: mine\n  normal: {power: 300, momentum: 25, stopping_time: 400, stopping_distance: 500,\n"
         "    tool_speed: 1500, tool_force: 150, elbow_speed: 1500, elbow_force: 150}\n")


def lint(safety, **options):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    command = [sys.executable, "-m", "breathless_kit.cli", "lint", str(MOTIF), "--safety", str(safety)]
    return subprocess.run(options.pop("prefix", []) + command, capture_output=True, text=True, env=env,
                          cwd=options.pop("cwd", ROOT), timeout=120, **options)


def refused(run, *words):
    assert run.returncode == 2, run.stdout + run.stderr
    assert "Traceback" not in run.stderr and run.stderr.count("\n") == 1, run.stderr   # one line, no traceback
    for w in words:
        assert w in run.stderr, (w, run.stderr)
    return run.stderr


def test_an_existing_file_without_a_suffix_is_read_as_a_file_not_called_unshipped(tmp_path):
    shadow = tmp_path / "shadow"                     # what /etc/shadow holds: lines of name:hash:…
    shadow.write_text("root:*:20228:0:99999:7:::\ndaemon:*:20228:0:99999:7:::\n")
    err = refused(lint(shadow), str(shadow), "not a safety configuration", "safety:")
    assert "not shipped" not in err and "20228" not in err           # and nothing of its content echoed
    mine = tmp_path / "mine"                          # a real configuration under a name without .yaml
    mine.write_text(VALID)
    ok = lint(mine)
    assert ok.returncode in (0, 1) and "controller mine normal" in ok.stdout, ok.stdout + ok.stderr
    # the system's own file, whoever runs this (readable or not): it is named as a file, never "not shipped"
    err = refused(lint("/etc/shadow"), "/etc/shadow")
    assert "not shipped" not in err and ("not a safety configuration" in err or "cannot be read" in err)


def test_a_name_that_is_neither_shipped_nor_a_file_lists_the_shipped_names(tmp_path):
    err = refused(lint("stagee", cwd=tmp_path), "'stagee'", "neither a shipped name nor a file", "YAML file's path")
    assert all(name in err for name in shipped_safety_configs()) and "stage" in shipped_safety_configs()
    refused(lint(tmp_path / "none.yaml"), "none.yaml", "no such file", "stage")
    refused(lint(tmp_path / "folder" / "cfg"), "cfg", "no such file")
    (tmp_path / "stage").write_text("not: this\n")      # a bare shipped name is the shipped one (./stage: the file)
    assert lint("stage", cwd=tmp_path).returncode == 0
    refused(lint("./stage", cwd=tmp_path), "stage", "not a safety configuration")


def test_a_folder_bad_yaml_a_list_and_a_malformed_block_are_each_named(tmp_path):
    refused(lint(tmp_path), str(tmp_path), "is a folder")
    bad = tmp_path / "bad.yaml"
    bad.write_text("safety:\n  normal: [1\n")
    refused(lint(bad), str(bad), "not valid YAML at line 3")
    listed = tmp_path / "list.yml"
    listed.write_text("- 1\n- 2\n")
    refused(lint(listed), str(listed), "not a safety configuration (it holds a list, not a mapping)")
    binary = tmp_path / "blob"
    binary.write_bytes(b"\xff\xfe\x00\x01")
    refused(lint(binary), str(binary), "not UTF-8")
    partial = tmp_path / "partial.yaml"
    partial.write_text(VALID.replace(" tool_force: 150,", ""))
    refused(lint(partial), str(partial), "safety.normal.tool_force: missing")


def test_a_file_that_cannot_be_read_says_so_naming_it(tmp_path):
    """A 0000-mode file. Root reads any file (CAP_DAC_OVERRIDE), so as root the CLI runs without
    that capability (util-linux ``setpriv``), as a user would; skipped where setpriv is missing."""
    locked = tmp_path / "locked.yaml"
    locked.write_text(VALID)
    locked.chmod(0)
    prefix = []
    if os.geteuid() == 0:
        setpriv = shutil.which("setpriv")
        if setpriv is None:
            pytest.skip("as root a 0000 file is readable, and setpriv (util-linux) is not here to drop that")
        drop = "-dac_override,-dac_read_search"
        prefix = [setpriv, f"--inh-caps={drop}", f"--bounding-set={drop}"]
    try:
        refused(lint(locked, prefix=prefix), str(locked), "cannot be read", "ermission denied")
    finally:
        locked.chmod(0o600)
