"""Notebook 03 in real JupyterLab through headless Chromium: the findings table, the controller's
readout beside the joint speeds (its numbers checked against a second computation), and moving a
fix slider changes the cell's verdict.

The readout's numbers are recomputed here from first principles, not through the kit's dynamics:
the centres of mass and the tool from a DH chain of the test's own, their velocities and
accelerations by finite differences in time on a 400 Hz grid, momentum as the time derivative of
Σ mⱼcⱼ, the joint torques by virtual work (τᵢ = Σⱼ mⱼ(c̈ⱼ + g ẑ)·∂cⱼ/∂qᵢ, UR's point-mass links),
power as Σ max(τᵢq̇ᵢ, 0), and the stopping distance from a constant deceleration after one period.
The limits are the configuration file's pendant numbers less the tolerances of UR's manual.
"""
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from breathless_kit.arm.controller import DT, PROTECTIVE_DECELERATION
from breathless_kit.arm.dynamics import GRAVITY, LINK_COM, LINK_MASS
from breathless_kit.arm.ur5e import DH_A, DH_ALPHA, DH_D
from breathless_kit.motion.motif import load_motif
from breathless_kit.safety.views import edit

pytestmark = [pytest.mark.browser, pytest.mark.slow]

NB = "notebooks/03_safety_lint.ipynb"
# the notebook's unsafe wave (its cell "A deliberately unsafe wave")
UNSAFE = {"joints.elbow.offset": 2.2, "joints.elbow.terms[0].amp": 0.5,
          "joints.elbow.terms[0].freq": 0.25, "joints.wrist_1.terms[0].freq": 1.6}
# UR e-Series manual, the safety controller's tolerances (SI): the readout shows each limit less these
MANUAL_TOLERANCE = {"momentum": 3.0, "power": 10.0, "stopping distance": 0.040, "tool speed": 0.050}
# the pendant's units in a configuration file, to SI
FILE_SCALE = {"momentum": ("momentum", 1.0), "power": ("power", 1.0),
              "stopping distance": ("stopping_distance", 1e-3), "tool speed": ("tool_speed", 1e-3)}
ROW = re.compile(r"^\s*(momentum|power|stopping distance|tool speed)\s+(\S+) / (\S+)\s+(\S+)\s+(\S+)\s*$")


def slider_cell() -> int:
    cells = json.loads(Path(NB).read_text())["cells"]
    return next(i for i, c in enumerate(cells) if "verdict = w.Output()" in "".join(c["source"]))


def cell_with(text: str) -> int:
    cells = json.loads(Path(NB).read_text())["cells"]
    return next(i for i, c in enumerate(cells) if text in "".join(c["source"]) and c["cell_type"] == "code")


def _points(q):
    """Centres of mass (N, 6, 3), the elbow joint and the tool flange (N, 3) in base, from the UR5e's
    DH table: T = Π Rz(qᵢ)·Tz(dᵢ)·Tx(aᵢ)·Rx(αᵢ)."""
    n = q.shape[0]
    T = np.broadcast_to(np.eye(4), (n, 4, 4))
    com, origins = [], []
    for i in range(6):
        c, s = np.cos(q[:, i]), np.sin(q[:, i])
        ca, sa = math.cos(DH_ALPHA[i]), math.sin(DH_ALPHA[i])
        A = np.zeros((n, 4, 4))
        A[:, 0] = np.stack([c, -s * ca, s * sa, DH_A[i] * c], axis=1)
        A[:, 1] = np.stack([s, c * ca, -c * sa, DH_A[i] * s], axis=1)
        A[:, 2] = [0.0, sa, ca, DH_D[i]]
        A[:, 3, 3] = 1.0
        T = T @ A
        origins.append(T[:, :3, 3])
        com.append(T[:, :3, :3] @ LINK_COM[i] + T[:, :3, 3])
    return np.stack(com, axis=1), origins[1], origins[5]


def independent_peaks(motif, config: dict, rate: float = 400.0) -> dict:
    """Peak momentum (kg·m/s), power (W), stopping distance (m) and tool speed (m/s) of ``motif``
    (no payload, TCP at the flange: asserted of ``config``), by the module docstring's route."""
    assert config["payload"]["mass"] == 0 and not any(config["tcp"]), "the recomputation has no payload or TCP"
    t = np.arange(int(motif.duration * rate) + 1) / rate
    q = motif.positions(t)
    d = lambda x: np.gradient(x, t, axis=0, edge_order=2)  # noqa: E731
    com, elbow, tool = _points(q)
    qd = d(q)
    momentum = np.linalg.norm(d(np.einsum("k,nki->ni", LINK_MASS, com)), axis=1)
    weight = LINK_MASS[None, :, None] * (d(d(com)) + np.array([0.0, 0.0, GRAVITY]))
    h, tau = 1e-6, np.zeros_like(q)
    for i in range(6):       # virtual work: each joint's torque is the work of the links' inertial
        dq = np.zeros(6)     # and gravity forces per unit turn of that joint
        dq[i] = h
        dc = (_points(q + dq)[0] - _points(q - dq)[0]) / (2 * h)
        tau[:, i] = np.einsum("nki,nki->n", weight, dc)
    power = np.clip(tau * qd, 0.0, None).sum(axis=1)
    tool_v, elbow_v = np.linalg.norm(d(tool), axis=1), np.linalg.norm(d(elbow), axis=1)
    brake = np.abs(qd).max(axis=1) / PROTECTIVE_DECELERATION     # s to a stop after the period DT
    stopping = np.maximum(tool_v, elbow_v) * (DT + 0.5 * brake)
    return {"momentum": momentum.max(), "power": power.max(), "stopping distance": stopping.max(),
            "tool speed": tool_v.max()}


def shown_readouts(text: str) -> dict:
    """``{limit set: (header, {quantity: (peak, limit, unit, mark)})}`` of the controller readouts shown."""
    out, current = {}, None
    for line in text.splitlines():
        head = re.search(r"against the controller's (\w+) limits", line)
        if head:
            current = out.setdefault(head.group(1), (line, {}))[1]
        elif current is not None and (row := ROW.match(line)):
            current[row.group(1)] = (float(row.group(2)), float(row.group(3)), row.group(4), row.group(5))
    return out


def test_notebook03_findings_readout_and_fix_sliders(jupyterlab):
    i = slider_cell()
    nb = jupyterlab.open(NB)
    try:
        nb.run_all()
        # computed while the kernel runs the notebook
        config = yaml.safe_load(Path("breathless_kit/arm/safety_configs/stage.yaml").read_text())["safety"]
        unsafe = edit(load_motif("motifs/waving.yaml"), UNSAFE)
        want = independent_peaks(unsafe, config)
        nb.wait_idle(timeout=180)
        # the grouped findings as a small table: one row per cause, the geometry first
        table = nb.wait_for_text(cell_with("FindingsTable(report)"), "the one to fix first on top")
        assert "cause" in table and "self_collision" in table and "joints.elbow.terms[0]" in table
        # the controller's readout beside the joint speeds, in both limit sets of the named configuration
        shown = nb.wait_for_text(cell_with("controller_readout_text(unsafe"), "against the controller's reduced limits")
        assert "wrist_1       vel" in shown  # the joint speeds in the same output, above
        readouts = shown_readouts(shown)
        assert sorted(readouts) == ["normal", "reduced"], shown
        for limit_set, (header, rows) in readouts.items():
            assert f"{limit_set} limits (stage," in header, header  # the set in force and the configuration
            assert sorted(rows) == sorted(want), shown
            worst = max(want[k] / rows[k][1] for k in want)   # the header's light: the worst of the rows
            assert header.split(": ")[1].startswith("red" if worst > 1 else "amber" if worst > 0.8 else "green"), header
            for k, (peak, limit, unit, mark) in rows.items():
                # 3 significant digits shown; the 100 Hz readout against this 400 Hz recomputation
                assert peak == pytest.approx(want[k], rel=0.01), (limit_set, k, shown)
                name, scale = FILE_SCALE[k]
                assert limit == pytest.approx(config[limit_set][name] * scale - MANUAL_TOLERANCE[k], rel=5e-3)
                ratio = want[k] / limit
                if abs(ratio - 0.8) > 0.01 and abs(ratio - 1.0) > 0.01:  # the light, away from its edges
                    assert mark == ("○!" if ratio > 1 else "◐" if ratio > 0.8 else "●"), (limit_set, k, ratio)
        assert {"kg·m/s", "W", "m", "m/s"} == {u for _, _, u, _ in readouts["normal"][1].values()}
        # the sliders start unsafe
        start = nb.wait_for_text(i, "time ×1.00")
        assert "amp = 0.5" in start and "self_collision" in start
        cell = nb.cell(i)
        elbow = cell.locator(".widget-slider", has_text="elbow amp").locator(".noUi-handle").first
        elbow.click()
        for _ in range(8):  # 0.50 → 0.10 in steps of 0.05, as a person does with the arrow keys
            elbow.press("ArrowLeft")
        seen = nb.wait_for_text(i, "amp = 0.1,")
        assert "self_collision" not in seen and "velocity" in seen  # clear of the arm, still too fast
        stretch = cell.locator(".widget-slider", has_text="time ×").locator(".noUi-handle").first
        stretch.click()
        for _ in range(10):  # ×1.0 → ×2.0
            stretch.press("ArrowRight")
        seen = nb.wait_for_text(i, "time ×2.00")
        assert "clean (profile stage)" in seen
        # shown by the cell's own ipywidgets.Output (a callback's bare print would land in the log console)
        assert "time ×2.00" in cell.locator(".widget-output").first.inner_text()
    finally:
        nb.close()
