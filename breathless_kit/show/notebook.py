"""``breathless notebook SHEET -o OUT.ipynb``: the live-show notebook, one cell per cue.

The operator steps through the cells as cues. The robot is one argument in the first
code cell (``ROBOT = "sim"``; ``"ur:HOST"`` on stage). The sheet path is written
relative to the notebook, so the notebook moves with the repository. Committed without
outputs; under CI it plays the cues on the fast simulated robot.
"""
from __future__ import annotations

import os
from pathlib import Path

from .sheet import load_sheet


def notebook_cells(sheet_path, robot: str = "sim", notebook_dir=None) -> list:
    """The cells as ``(kind, source)`` pairs (kind ``"markdown"`` or ``"code"``)."""
    sheet = load_sheet(sheet_path)
    rel = os.path.relpath(Path(sheet_path).resolve(), Path(notebook_dir or ".").resolve())
    cells = [
        ("markdown", f"# Live show: {Path(sheet_path).name}\n\n"
                     "One cell per cue: run them in order (Shift-Enter) as the show goes. "
                     "The runner widget below does the same from buttons (GO, hold, skip), and shows the "
                     "current and next cue and the countdown. The show is linted strictly before anything "
                     "moves; the state is saved at every change, so after a crash run the cells again "
                     "from the cue the widget shows.\n\n"
                     "Rehearse on the simulated robot (`ROBOT = \"sim\"`), perform with "
                     "`ROBOT = \"ur:<controller address>\"`."),
        ("code", f'ROBOT = "{robot}"\nSHEET = "{rel}"'),
        ("code", "from breathless_kit.show.live import open_show\n\nshow = open_show(SHEET, robot=ROBOT)\n"
                 "show.summary()"),
        ("code", "show.widget()"),
    ]
    for c in sheet.cues:
        length = f"{c.duration:g} s" if c.duration else ("until the tap" if c.kind == "wait_for_tap" else "until GO")
        bits = [f"**Cue {c.index + 1}: {c.label}** ({c.kind}, {length})"]
        if c.notes:
            bits.append(f"Dancer: {c.notes}")
        if c.lighting:
            bits.append(f"Lighting: {c.lighting}")
        if c.music:
            bits.append(f"Music: {c.music.name}")
        cells.append(("markdown", "  \n".join(bits)))
        cells.append(("code", f"show.cue({c.index + 1})"))
    cells.append(("code", "show.close()\nshow.status()"))
    return cells


def write_notebook(sheet_path, out, robot: str = "sim"):
    """Write the live-show notebook to ``out`` (no outputs); returns the path."""
    import nbformat

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    for k, (kind, src) in enumerate(notebook_cells(sheet_path, robot, notebook_dir=out.parent)):
        cell = nbformat.v4.new_markdown_cell(src) if kind == "markdown" else nbformat.v4.new_code_cell(src)
        cell.id = f"cell-{k:03d}"   # stable ids: generating it again changes nothing
        nb.cells.append(cell)
    nbformat.write(nb, str(out))
    return out
