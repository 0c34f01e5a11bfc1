"""``make demo`` / ``breathless demo``: a headless gallery of the motif library.

:func:`run_demo` samples every motif in a folder and writes ``out/demo/index.html``:
per motif an offline 3D preview (``<name>/preview.html``, opens from ``file://``), a
PNG of its joint curves and its peak readout against the stage profile.

Other areas add their own sections through :data:`DEMO_SECTIONS`: each entry names
``"module:function"``; when the module exists, ``function(out_dir)`` is called with the
output folder (a ``Path``; write any files there and link them relatively) — and with
``motifs=`` (``dict`` stem → :class:`~breathless_kit.motion.motif.Motif`, already loaded) if
the function has a ``motifs`` parameter — and returns an HTML fragment (or ``None``), or
``(fragment, problem)`` where ``problem`` says what failed (None: it passed). An error inside
one is reported in its section and on standard error, not hidden; a failed section (an error,
or a problem it reports) makes the gallery's first line say so and ``breathless demo`` exit 1,
naming the section on standard error.

Which motifs (:func:`demo_motifs`): ``motifs/`` in the working folder when there is one (your
own library), else the kit's sample library in the folder it was installed from (``make
setup`` installs the kit from its clone, editable: ``breathless demo`` then works from any
folder, the gallery written to ``out/demo`` there); an installation without its source folder
(a wheel) carries no sample library and is told what to do. The rehearsal section reads the
sample show from the same folder (``media/show``).
"""
from __future__ import annotations

import html
import importlib
import sys
import time
from pathlib import Path

KIT_ROOT = Path(__file__).resolve().parents[1]
"""The folder the kit was installed from (a clone: ``motifs/``, ``media/``), when it is one."""


def demo_motifs(folder=None) -> tuple[Path, str]:
    """The motif folder of a demo and a line saying whose: ``folder`` as given, else ``motifs/`` here,
    else the kit's sample library (:data:`KIT_ROOT`); a UserError (exit 2) that says what to do."""
    from .core.errors import UserError

    if folder is not None:
        folder = Path(folder)
        if not folder.is_dir():
            raise UserError(f"--motifs {folder}: no such folder; give a folder of motif files (*.yaml)")
        return folder, f"motifs: {folder}"
    here = Path("motifs")
    if here.is_dir():
        return here, "motifs: motifs/ in this folder"
    own = KIT_ROOT / "motifs"
    if own.is_dir() and any(own.glob("*.yaml")):
        return own, f"motifs: the kit's sample library ({own})"
    raise UserError(f"no motifs/ folder in {Path.cwd()}, and this installation of breathless-kit has no "
                    "sample library beside it (installed without its source folder); run `breathless demo --motifs "
                    "FOLDER` with a folder of motif files (*.yaml), or, in a clone of breathless-kit, `make demo`")


DEMO_SECTIONS = [
    "breathless_kit.safety.report:demo_section",
    "breathless_kit.show.rehearse:demo_section",
]
"""Hooks called after the gallery, in order: ``"module:function"`` (see the module doc)."""


def _load_section(spec: str):
    module_name, _, func_name = spec.partition(":")
    return getattr(importlib.import_module(module_name), func_name)


def _call_section(func, out_dir: Path, motifs: dict):
    import inspect

    try:
        wants_motifs = "motifs" in inspect.signature(func).parameters
    except (TypeError, ValueError):
        wants_motifs = False
    return func(out_dir, motifs=motifs) if wants_motifs else func(out_dir)


def _progress(total: int, progress):
    """A tqdm bar on standard error (``progress`` True, or None when it is a terminal), on a file, or none."""
    from tqdm import tqdm

    if progress is None:
        progress = sys.stderr.isatty()
    file = progress if hasattr(progress, "write") else sys.stderr
    return tqdm(total=total, file=file, disable=not progress, unit="step", mininterval=0.5, dynamic_ncols=True,
                desc="demo: ", bar_format="{desc}{n_fmt}/{total_fmt} |{bar}| {elapsed}")


def _sections(out_dir: Path, motifs: dict, specs, bar=None, failures=None) -> list[str]:
    out = []
    failures = [] if failures is None else failures
    for spec in specs:
        if bar is not None:
            bar.set_description(f"demo: {spec.rpartition('.')[2].partition(':')[0]} section")
        t0 = time.perf_counter()
        try:
            fragment = _call_section(_load_section(spec), out_dir, motifs)
            if isinstance(fragment, tuple):
                fragment, problem = fragment
                if problem:
                    failures.append((spec, str(problem)))
                    fragment = f"<p class=error>{html.escape(spec)} failed: {html.escape(str(problem))}</p>" + \
                        (fragment or "")
        except Exception as e:  # a broken section must not hide the gallery, nor be hidden
            failures.append((spec, str(e) or repr(e)))
            fragment = f"<p class=error>{html.escape(spec)} failed: {html.escape(str(e) or repr(e))}</p>"
        if bar is not None:
            bar.update(1)
        if fragment:
            took = f'<p class="meta">({html.escape(spec)}: {time.perf_counter() - t0:.1f} s)</p>'
            out.append(f'<section class="extra">{fragment}{took}</section>')
    return out


def _card(stem: str, motif, status: str, peaks: str) -> str:
    desc = html.escape(motif.description or "")
    return f"""<div class="card">
<h2>{html.escape(motif.name)}</h2>
<p class="meta">{motif.duration:g} s · facing {html.escape(motif.facing_label or f"{motif.facing:.2f} rad")}
 · <span class="{status}">● {status}</span></p>
<p>{desc}</p>
<a href="{stem}/preview.html"><img src="{stem}/joints.png" alt="joint curves of {html.escape(motif.name)}"></a>
<p><a href="{stem}/preview.html">3D preview</a> · {peaks}</p>
</div>"""


_STYLE = """body {font-family: sans-serif; margin: 2em; background: #faf9f7; color: #222}
.grid {display: grid; grid-template-columns: repeat(auto-fill, minmax(420px, 1fr)); gap: 1.2em}
.card {background: white; border: 1px solid #ddd; border-radius: 6px; padding: 0.8em}
.card img {width: 100%} .meta {color: #666; font-size: 90%}
.green {color: #2e7d32} .amber {color: #ef8f00} .red {color: #c62828} .error {color: #c62828}
section.extra {margin-top: 2em}"""


def run_demo(motif_dir="motifs", out_dir="out/demo", *, rate: float | None = None, sections=None,
             detail: float = 0.004, progress=None) -> Path:
    """:func:`build_demo`'s ``index.html`` (the failures are on its first line and standard error)."""
    return build_demo(motif_dir, out_dir, rate=rate, sections=sections, detail=detail, progress=progress)[0]


def build_demo(motif_dir="motifs", out_dir="out/demo", *, rate: float | None = None, sections=None,
               detail: float = 0.004, progress=None) -> tuple[Path, list]:
    """Write the gallery of every motif in ``motif_dir`` to ``out_dir``; returns ``index.html``.

    Each motif is sampled at ``rate`` Hz (default: the controller's rate); its preview
    animates the samples at 30 fps. ``sections`` overrides :data:`DEMO_SECTIONS`.
    ``progress``: a progress bar (tqdm) of motifs and sections on standard error — by
    default when it is a terminal (``make demo``); True, False, or a file to write it to.
    Returns ``(index.html, failures)``: ``failures`` the ``(section, what failed)`` pairs, also
    printed on standard error and said on the gallery's first line.
    Raises :class:`~breathless_kit.core.errors.MotifError` (exit 2) naming every bad file.
    """
    from .design import sinusoids as design
    from .core.errors import UserError
    from .motion.motif import DEFAULT_RATE, load_motifs
    from .preview.plot import save_joint_plot
    from .preview.scene import preview

    rate = DEFAULT_RATE if rate is None else rate

    motif_dir, out_dir = Path(motif_dir), Path(out_dir)
    motifs = load_motifs(motif_dir)
    if not motifs:
        raise UserError(f"{motif_dir}: no motif files (*.yaml) to show")
    out_dir.mkdir(parents=True, exist_ok=True)
    limits = design.readout_limits("stage")
    cards = []
    specs = DEMO_SECTIONS if sections is None else sections
    bar = _progress(len(motifs) + len(specs), progress)
    t0 = time.perf_counter()
    for stem, motif in motifs.items():
        bar.set_description(f"demo: motif {stem}")
        t, q = motif.sample(rate)
        folder = out_dir / stem
        preview(t, q, folder / "preview.html", detail=detail)
        save_joint_plot(t, q, folder / "joints.png", title=f"{motif.name} ({motif.duration:g} s)")
        rows = design.readout(motif, t[:: max(1, int(rate // 100))], limits)
        worst = max((r.status for r in rows), key=["green", "amber", "red"].index)
        v = max(rows, key=lambda r: r.bound_velocity / r.velocity_limit)
        peaks = f"peak |v| {v.bound_velocity:.2f} rad/s on {v.joint} (limit {v.velocity_limit:g})"
        cards.append(_card(stem, motif, worst, peaks))
        bar.update(1)
    elapsed = time.perf_counter() - t0
    failures = []
    extra = _sections(out_dir, motifs, specs, bar, failures)
    bar.set_description("demo: done")
    bar.close()
    for spec, why in failures:
        print(f"demo: section {spec} failed: {why}", file=sys.stderr)
    if failures:
        verdict = (f'<p id="verdict" class="error">FAILED: {len(failures)} of {len(specs)} section(s) — '
                   + "; ".join(f"{html.escape(spec)}: {html.escape(why[:300])}" for spec, why in failures) + "</p>")
    else:
        verdict = (f'<p id="verdict" class="green">Everything passed: {len(motifs)} motifs and '
                   f"{len(specs)} section(s).</p>")
    page = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>breathless-kit demo</title><style>{_STYLE}</style></head>
<body>
{verdict}
<h1>breathless-kit: the motif library</h1>
<p>{len(motifs)} motifs from <code>{html.escape(motif_dir.name)}/</code>, sampled at {rate:g} Hz.
Click a plot for its 3D preview (offline; drag to orbit). Peaks are judged against the
stage safety profile. Gallery built in {elapsed:.1f} s.</p>
<div class="grid">
{chr(10).join(cards)}
</div>
{chr(10).join(extra)}
</body></html>
"""
    index = out_dir / "index.html"
    index.write_text(page, encoding="utf-8")
    return index, failures
