"""A take's fix, tried: ``breathless clean`` or ``play … --fit`` run on the whole take in memory.

The lint of a trajectory file or a recording names a tool for what slowing down cures
(``play … --fit`` for a trajectory, ``breathless clean`` for a recording, ``clean`` for a joint
wound past its range) and offers it only once it has run it: :func:`try_tool` runs
:func:`~.retime.retime` as ``play --fit`` does (a take with uneven stamps cleaned first, as play
does) or :func:`~.clean.clean`, the output linted by the tool itself, and hands back a
:class:`FitTrial` (the output's lint, the stretch; or what the tool refused). The tools lint
with the lint, so the lint cannot import them: this module sits above both and is handed in
(``tools=``) by :func:`lint` — the package's ``safety.lint`` — and ``breathless lint FILE``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .lint import lint as _plain_lint
from .clean import clean
from .findings import SafetyError
from .retime import RetimeRefused, retime


@dataclass
class FitTrial:
    """What a tool did to a take: ``tool`` (``"clean"`` or ``"play --fit"``), ``report`` the lint
    of its output (None when it refused), ``info`` its :class:`~.retime.RetimeInfo`, ``refused``
    the kinds that stopped it (what slowing cannot cure), ``error`` any other reason."""

    tool: str
    report: object = None
    info: object = None
    refused: tuple = ()
    error: str = ""

    def clears(self, f) -> bool:
        """The output has no blocking finding of ``f``'s check on ``f``'s joint."""
        return self.report is not None and not any(
            g.kind == f.kind and g.joint == f.joint and g.near_dancer == f.near_dancer and g.severity == "error"
            for g in self.report.findings)

    def change(self) -> dict:
        """``{tool: {stretch, added_s, spans}}``: what the fix applies (``Finding.change``)."""
        return {self.tool: {"stretch": round(self.info.stretch, 4), "added_s": round(self.info.added, 3),
                            "spans": len(self.info.spans)}}


def try_tool(tool: str, trajectory, profile, stage, **safety) -> FitTrial:
    """Run ``tool`` on ``trajectory`` (``(t, q)`` or a loader of it) with ``profile`` and ``stage``
    (and the lint's controller configuration: ``safety``, ``limit_set``, ``limits``)."""
    from ..core.errors import UserError

    try:
        t, q = trajectory() if callable(trajectory) else trajectory
        t, q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
        if tool == "clean" or (t.size > 2 and np.ptp(np.diff(t)) > 1e-6):   # what clean and play do first
            _, info = clean(t, q, profile=profile, stage=stage, hints=False, **safety)
            info = info.retime
        else:
            _, _, info = retime(t - t[0], q, profile, stage, hints=False, **safety)
    except RetimeRefused as e:
        return FitTrial(tool, refused=tuple(dict.fromkeys(g.kind for g in e.report.findings)))
    except SafetyError as e:          # retimed, and still failing
        return FitTrial(tool, error=f"its output still fails ({', '.join(sorted(e.report.kinds()))})")
    except UserError as e:
        return FitTrial(tool, error=str(e).splitlines()[0])
    except Exception as e:            # noqa: BLE001 — a fault of the tool on this take must not break the lint
        return FitTrial(tool, error=f"it failed on this take ({type(e).__name__}; please report the file)")
    return FitTrial(tool, report=info.report, info=info)


def lint(t, q, profile="stage", **kwargs):
    """:func:`.lint.lint` with the take's tools at hand: a trajectory's (a recording's) speed fix is
    checked by running ``play … --fit`` (``clean``) on it. The package's ``safety.lint``."""
    kwargs.setdefault("tools", try_tool)
    return _plain_lint(t, q, profile, **kwargs)


__all__ = ["FitTrial", "try_tool", "lint"]
