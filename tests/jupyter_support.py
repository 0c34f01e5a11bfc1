"""Real JupyterLab in real headless Chromium, for the tests that use notebooks as people do.

One JupyterLab server per test session (``jupyterlab`` fixture, in ``conftest.py``) serves
a temporary copy of the repository (notebooks, motifs, media; never the work tree itself,
so a test run leaves no outputs or checkpoints behind). The kernels are the venv's Python
with this checkout first on ``PYTHONPATH``. Chromium is Debian's (``make chromium``),
driven by Playwright for Python with ``executable_path``; nothing is downloaded.

::

    def test_something(jupyterlab):
        nb = jupyterlab.open("notebooks/02_sinusoid_design.ipynb")   # a page with the notebook
        nb.run_all()
        nb.wait_idle()
        nb.click_button("save")                 # a widget button, by its label
        nb.wait_for_text(3, "saved")            # cell 3's output shows the text
        nb.close()

``open`` returns a :class:`NotebookPage`. Cells are driven through JupyterLab's own command
registry (the commands its menus and keyboard shortcuts call; the page exposes the app as
``window.jupyterapp``), widgets and toolbar buttons by real clicks.
"""
from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path

from chromium import FLAGS, chromium_path

REPO = Path(__file__).resolve().parents[1]
# What a notebook may read from the repository; .git, .venv and outputs are never copied.
COPIED = ("notebooks", "motifs", "media", "README.md")
# Playwright starts Chromium itself: its own headless switch and profile replace ours.
PLAYWRIGHT_FLAGS = [f for f in FLAGS if f not in ("--headless", "--hide-scrollbars")]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def new_notebook(cells: list[str]) -> dict:
    """A notebook (nbformat 4) of code cells, without outputs, as a dict."""
    return {
        "cells": [{"cell_type": "code", "execution_count": None, "metadata": {}, "outputs": [],
                   "source": src} for src in cells],
        "metadata": {"kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
                     "language_info": {"name": "python"}},
        "nbformat": 4, "nbformat_minor": 5,
    }


class JupyterLab:
    """A JupyterLab server on 127.0.0.1 over a scratch copy of the repo, and a browser for it."""

    def __init__(self, env: dict | None = None, start_timeout: float = 90.0):
        self.root = Path(tempfile.mkdtemp(prefix="breathless-lab-"))
        for name in COPIED:
            src = REPO / name
            if src.is_dir():
                shutil.copytree(src, self.root / name, ignore=shutil.ignore_patterns(
                    "__pycache__", ".ipynb_checkpoints", "*.egg-info"))
            elif src.exists():
                shutil.copy2(src, self.root / name)
        self.port = free_port()
        self.token = secrets.token_hex(16)
        self.url = f"http://127.0.0.1:{self.port}"
        config = self.root / ".jupyter"
        env = {**os.environ, **(env or {}),
               "PYTHONPATH": os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p),
               "JUPYTER_CONFIG_DIR": str(config / "config"), "JUPYTER_RUNTIME_DIR": str(config / "runtime"),
               "JUPYTERLAB_WORKSPACES_DIR": str(config / "workspaces"), "IPYTHONDIR": str(config / "ipython"),
               "MPLBACKEND": "Agg", "SDL_AUDIODRIVER": "dummy"}
        cmd = [sys.executable, "-m", "jupyterlab", "--no-browser", "--ServerApp.ip=127.0.0.1",
               f"--ServerApp.port={self.port}", "--ServerApp.port_retries=0",
               f"--IdentityProvider.token={self.token}", f"--ServerApp.root_dir={self.root}",
               "--LabApp.expose_app_in_browser=True", "--LabApp.news_url=None",
               "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
               "--ServerApp.shutdown_no_activity_timeout=0"]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            cmd.append("--allow-root")
        self.log_path = self.root / "jupyterlab.log"
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen(cmd, cwd=self.root, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        self._wait_ready(start_timeout)
        self._pw = self._browser = None

    # -- server ------------------------------------------------------------------------
    def api(self, path: str, method: str = "GET", body=None, timeout: float = 10.0):
        """A call to the server's REST API (token auth); JSON in and out."""
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(f"{self.url}/api/{path.lstrip('/')}", data=data, method=method,
                                     headers={"Authorization": f"token {self.token}",
                                              "Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=timeout) as r:
            text = r.read()
        return json.loads(text) if text else None

    def _wait_ready(self, timeout: float):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"JupyterLab exited ({self.proc.returncode}):\n{self.log()[-3000:]}")
            try:
                self.api("status", timeout=2.0)
                return
            except (urllib.error.URLError, ConnectionError, OSError):
                time.sleep(0.25)
        raise RuntimeError(f"JupyterLab did not answer within {timeout:.0f} s:\n{self.log()[-3000:]}")

    def log(self) -> str:
        """What the server (and its kernels) printed so far."""
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def write_notebook(self, relpath: str, cells: list[str]) -> str:
        """Write a small notebook of code cells into the served folder; returns its path."""
        path = self.root / relpath
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(new_notebook(cells), indent=1))
        return relpath

    # -- browser -----------------------------------------------------------------------
    @property
    def browser(self):
        if self._browser is None:
            from playwright.sync_api import sync_playwright

            self._pw = sync_playwright().start()
            self._browser = self._pw.chromium.launch(executable_path=chromium_path(), headless=True,
                                                     args=PLAYWRIGHT_FLAGS)
        return self._browser

    def open(self, relpath: str, timeout: float = 90.0, width: int = 1400, height: int = 1000,
             before=None) -> "NotebookPage":
        """Open a notebook of the served folder in a fresh browser page, its kernel started.

        ``before(page)`` runs before the page loads (e.g. to route or block requests).
        """
        context = self.browser.new_context(viewport={"width": width, "height": height})
        page = context.new_page()
        if before is not None:
            before(page)
        # ?reset: a fresh workspace, so tabs of earlier tests are not restored beside this one
        page.goto(f"{self.url}/lab/tree/{relpath}?reset&token={self.token}", timeout=timeout * 1000)
        nb = NotebookPage(self, page, relpath)
        nb._wait_kernel(timeout)
        return nb

    def close(self):
        try:
            if self._browser is not None:
                self._browser.close()
            if self._pw is not None:
                self._pw.stop()
        finally:
            self._browser = self._pw = None
            if self.proc.poll() is None:
                try:
                    os.killpg(self.proc.pid, signal.SIGTERM)
                    self.proc.wait(timeout=15)
                except (ProcessLookupError, subprocess.TimeoutExpired):
                    try:
                        os.killpg(self.proc.pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
                    self.proc.wait(timeout=5)
            self._log.close()
            shutil.rmtree(self.root, ignore_errors=True)


# JavaScript run in the page: the current notebook panel of the exposed app.
_PANEL = "(() => { const w = window.jupyterapp && window.jupyterapp.shell.currentWidget; " \
         "return (w && w.content && w.sessionContext) ? w : null; })()"


# JavaScript that scrolls an element into view (the least scroll that shows it, as a person
# scrolls) and resolves once the browser has rendered it there (content-visibility lets it skip
# cells off screen until a frame finds them on screen; a hidden element resolves after 30 frames,
# and a page that draws no frames, in background, after 2 s).
_SCROLL_TO = """el => new Promise(done => { let frames = 0; el.scrollIntoView({block: 'nearest'});
  const check = () => (el.checkVisibility({contentVisibilityAuto: true}) || ++frames > 30)
    ? requestAnimationFrame(() => done()) : requestAnimationFrame(check);
  requestAnimationFrame(check); setTimeout(done, 2000); })"""


class NotebookPage:
    """One notebook open in JupyterLab in Chromium."""

    def __init__(self, lab: JupyterLab, page, relpath: str):
        self.lab, self.page, self.relpath = lab, page, relpath

    # -- kernel and cells --------------------------------------------------------------
    def js(self, expression: str, arg=None):
        """Evaluate a JavaScript function body ``(panel, arg) => …`` against the notebook panel."""
        return self.page.evaluate(f"([arg]) => {{ const panel = {_PANEL}; return ({expression})(panel, arg); }}",
                                  [arg])

    def kernel_status(self) -> str | None:
        return self.js("(p) => p && p.sessionContext.session && p.sessionContext.session.kernel "
                       "? p.sessionContext.session.kernel.status : null")

    def _wait_kernel(self, timeout: float):
        # the document loaded and its cells rendered, the session ready, the kernel idle
        self.page.wait_for_function(f"() => {{ const p = {_PANEL}; return p && p.context.isReady "
                                    "&& p.content.widgets.length > 0 && p.sessionContext.isReady "
                                    "&& p.sessionContext.session && p.sessionContext.session.kernel "
                                    "&& p.sessionContext.session.kernel.status === 'idle'; }",
                                    timeout=timeout * 1000)

    @property
    def n_cells(self) -> int:
        return self.js("(p) => p.content.widgets.length")

    def command(self, name: str, args: dict | None = None):
        """Run a JupyterLab command (what a menu item or shortcut runs), e.g. ``notebook:run-all-cells``.

        Returns once the command has started, not when it finishes (a run command's promise
        settles only when its cells have run): use :meth:`wait_idle` to wait for them.
        """
        self.page.evaluate("([n, a]) => { window.jupyterapp.commands.execute(n, a); }", [name, args or {}])

    def select(self, index: int):
        self.js("(p, i) => { p.content.activeCellIndex = i; p.content.mode = 'command'; }", index)

    def run_cell(self, index: int):
        """Run cell ``index`` (0-based) as Ctrl+Enter does; returns at once (the kernel may still be busy)."""
        self.select(index)
        self.command("notebook:run-cell")

    def run_all(self):
        self.command("notebook:run-all-cells")

    def interrupt(self):
        """Press the toolbar's stop button (interrupt the kernel), as the operator does."""
        self.scope().locator("[data-command='notebook:interrupt-kernel']").first.click()

    def wait_running(self, index: int, timeout: float = 30.0):
        """Wait until cell ``index`` is running (its prompt shows ``[*]`` and the kernel is busy)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.js("(p, i) => p.sessionContext.session.kernel.status === 'busy' && "
                       "p.content.widgets[i].promptNode.textContent.includes('*')", index):
                return
            time.sleep(0.05)
        raise TimeoutError(f"{self.relpath}: cell {index} did not start within {timeout:.0f} s")

    def execution_count(self, index: int):
        return self.js("(p, i) => p.content.widgets[i].model.executionCount", index)

    def wait_idle(self, timeout: float = 120.0):
        """Wait until every queued cell has run and the kernel is idle; raises on a cell error."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            busy = self.js("(p) => p.sessionContext.session.kernel.status !== 'idle' || "
                           "p.content.widgets.some(c => c.model.type === 'code' && "
                           "c.promptNode && c.promptNode.textContent.includes('*'))")
            if not busy:
                break
            time.sleep(0.1)
        else:
            raise TimeoutError(f"{self.relpath}: cells still running after {timeout:.0f} s")
        errors = self.errors()
        if errors:
            raise AssertionError(f"{self.relpath}: a cell raised:\n" + "\n".join(errors))

    def errors(self) -> list[str]:
        """The text of every error output in the notebook."""
        return self.js("(p) => p.content.widgets.flatMap(c => c.model.type !== 'code' ? [] : "
                       "Array.from({length: c.model.outputs.length}, (_, k) => c.model.outputs.get(k).toJSON())"
                       ".filter(o => o.output_type === 'error').map(o => o.ename + ': ' + o.evalue))")

    # -- reading and clicking ----------------------------------------------------------
    def scope(self):
        """The locator of this notebook's panel (toolbar and cells; not other restored tabs)."""
        panel_id = self.js("(p) => p.id")
        return self.page.locator(f"[id='{panel_id}']")

    def cell(self, index: int):
        """The Playwright locator of cell ``index``."""
        return self.scope().locator(".jp-Notebook .jp-Cell").nth(index)

    def output_text(self, index: int) -> str:
        """What a person sees in cell ``index``'s output area (widgets included), as text.

        The output is scrolled into view first, as a person scrolls to it: in JupyterLab's
        default windowing mode (``contentVisibility``) a cell off screen is not rendered
        (``content-visibility: auto``), so its ``innerText`` is empty although its outputs are
        there. The text is read once the browser has laid the cell out on screen.
        """
        area = self.cell(index).locator(".jp-Cell-outputArea")
        if not area.count():
            return ""
        area = area.first
        area.evaluate(_SCROLL_TO)
        return area.inner_text()

    def wait_for_text(self, index: int, text: str, timeout: float = 30.0) -> str:
        """Wait until cell ``index``'s output shows ``text``; returns the whole output text."""
        deadline = time.monotonic() + timeout
        seen = ""
        while time.monotonic() < deadline:
            seen = self.output_text(index)
            if text in seen:
                return seen
            time.sleep(0.05)
        raise TimeoutError(f"{self.relpath} cell {index}: {text!r} not shown within {timeout:.0f} s; "
                           f"it shows:\n{seen[-2000:]}")

    def button(self, label: str, index: int | None = None):
        """A widget button by its label (in cell ``index``'s output, or anywhere in the notebook)."""
        scope = self.cell(index) if index is not None else self.scope()
        return scope.locator("button.jupyter-button, button.widget-button", has_text=label).first

    def click_button(self, label: str, index: int | None = None):
        self.button(label, index).click()

    def screenshot(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.page.screenshot(path=str(path))
        return path

    def close(self, shutdown_kernel: bool = True):
        """Close the page; by default shut its kernel down too (other tests get a fresh one)."""
        try:
            if shutdown_kernel:
                kid = self.js("(p) => p && p.sessionContext.session && p.sessionContext.session.kernel "
                              "? p.sessionContext.session.kernel.id : null")
                if kid:
                    try:
                        self.lab.api(f"kernels/{kid}", method="DELETE")
                    except Exception:
                        pass
        finally:
            self.page.context.close()
