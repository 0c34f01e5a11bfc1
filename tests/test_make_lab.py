"""`make lab` starts JupyterLab (as root too), prints its URL with the token, and answers on it."""
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from jupyter_support import free_port

REPO = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)

pytestmark = pytest.mark.skipif(shutil.which("make") is None or not (VENV / ".installed").exists(),
                                reason="needs make and the kit's venv (make setup)")


def _status(url: str) -> int:
    try:
        with urllib.request.urlopen(url, timeout=3) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code


def test_make_lab_prints_its_token_url_and_answers_on_it(tmp_path):
    port = free_port()
    (tmp_path / "hello.ipynb").write_text('{"cells": [], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}')
    env = {**os.environ, "JUPYTER_CONFIG_DIR": str(tmp_path / "cfg"), "JUPYTER_RUNTIME_DIR": str(tmp_path / "rt"),
           "JUPYTERLAB_WORKSPACES_DIR": str(tmp_path / "ws")}
    # -o: the venv is ready (its stamp stays as it is); LAB_ARGS: no browser to open here.
    cmd = ["make", "--no-print-directory", "-o", str(VENV / ".installed"), "lab", f"VENV={VENV}",
           f"LAB_PORT={port}", f"LAB_DIR={tmp_path}", "LAB_ARGS=--no-browser"]
    lab = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           stdin=subprocess.DEVNULL, text=True, start_new_session=True)
    try:
        lines = []
        deadline = time.monotonic() + 60
        url = None
        while url is None and time.monotonic() < deadline:
            line = lab.stdout.readline()
            assert line, "make lab ended early:\n" + "".join(lines)
            lines.append(line)
            m = re.search(rf"(http://127\.0\.0\.1:{port}/lab\?token=([0-9a-f]{{32,}}))", line)
            if m:
                url, token = m.groups()
        assert url, "no URL with its token printed:\n" + "".join(lines)
        said_root = any("--allow-root" in line for line in lines)
        assert said_root == (os.geteuid() == 0)
        # It answers on that URL: the token opens the lab, no token is refused.
        while time.monotonic() < deadline:
            try:
                if _status(f"http://127.0.0.1:{port}/api/status?token={token}") == 200:
                    break
            except (urllib.error.URLError, OSError):
                pass
            time.sleep(0.2)
        assert _status(url) == 200
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/contents?token={token}", timeout=5) as r:
            assert "hello.ipynb" in r.read().decode()  # serving LAB_DIR
        assert _status(f"http://127.0.0.1:{port}/api/contents") == 403
    finally:
        os.killpg(lab.pid, signal.SIGTERM)
        try:
            lab.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(lab.pid, signal.SIGKILL)
            lab.wait()
        lab.stdout.close()
