"""Headless Chromium for the browser tests: screenshots and DOM dumps of local pages.

The Makefile installs Debian's ``chromium`` (``make chromium``). Every run gets a
fresh profile folder, no network services, and software WebGL (SwiftShader) so that
meshcat's three.js viewer renders without a GPU or a display.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--no-first-run",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-default-apps",
    "--hide-scrollbars",
    "--mute-audio",
    "--allow-file-access-from-files",
)


def chromium_path() -> str:
    """The Chromium executable; a clear error naming the install command when missing."""
    for name in (os.environ.get("CHROMIUM"), "chromium", "chromium-browser", "/usr/bin/chromium"):
        if name and shutil.which(name):
            return shutil.which(name)
    raise FileNotFoundError("the browser tests need Chromium: run `make chromium` "
                            "(or `sudo apt-get install chromium`)")


def _as_url(target) -> str:
    text = str(target)
    if "://" in text:
        return text
    return Path(text).resolve().as_uri()


def _run(args: list[str], timeout: float) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        cmd = [chromium_path(), *FLAGS, f"--user-data-dir={profile}", *args]
        return subprocess.run(cmd, capture_output=True, timeout=timeout, env={**os.environ, "HOME": profile})


def screenshot(url, png_path, width: int = 1000, height: int = 700, wait_ms: int = 4000,
               timeout: float = 60.0) -> Path:
    """Render ``url`` (a URL or a local file path) headless and save a PNG; returns its path.

    ``wait_ms`` is virtual time for scripts to run (page load, WebGL draw) before the shot.
    """
    png_path = Path(png_path).resolve()
    png_path.parent.mkdir(parents=True, exist_ok=True)
    png_path.unlink(missing_ok=True)
    result = _run([f"--screenshot={png_path}", f"--window-size={width},{height}",
                   f"--virtual-time-budget={wait_ms}", _as_url(url)], timeout)
    if not png_path.exists():
        raise RuntimeError(f"chromium wrote no screenshot of {url} (exit {result.returncode}):\n"
                           + result.stderr.decode(errors="replace")[-2000:])
    return png_path


def dump_dom(url, wait_ms: int = 3000, timeout: float = 60.0) -> str:
    """The page's DOM after its scripts ran for ``wait_ms`` (virtual time), as HTML text."""
    result = _run([f"--virtual-time-budget={wait_ms}", "--dump-dom", _as_url(url)], timeout)
    if result.returncode != 0:
        raise RuntimeError(f"chromium could not load {url} (exit {result.returncode}):\n"
                           + result.stderr.decode(errors="replace")[-2000:])
    return result.stdout.decode(errors="replace")
