"""Shared test settings: tests never need a display, a network, a robot or a person."""
import os

os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")
