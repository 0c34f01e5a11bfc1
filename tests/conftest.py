"""Shared test settings: tests never need a display, a network, a robot or a person."""
import os

os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")

# Paths in the tests (``motifs/``, ``media/``) are relative to the repository root.
from pathlib import Path as _Path

os.chdir(_Path(__file__).resolve().parents[1])
