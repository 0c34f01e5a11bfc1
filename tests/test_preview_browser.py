"""A real browser opens an offline preview from file:// and draws the robot."""
import numpy as np
import pytest

from breathless_kit.preview import scene

pytestmark = pytest.mark.browser


def _pixels(path):
    import matplotlib.image

    return matplotlib.image.imread(path)[..., :3]


def test_headless_chromium_draws_the_robot(tmp_path):
    import chromium

    stage = scene.stage_scene()
    with_robot = stage.save(tmp_path / "robot.html")
    stage.robot.delete()
    without = stage.save(tmp_path / "empty.html")
    a = _pixels(chromium.screenshot(with_robot, tmp_path / "robot.png", width=800, height=600))
    b = _pixels(chromium.screenshot(without, tmp_path / "empty.png", width=800, height=600))
    assert a.shape == b.shape == (600, 800, 3)
    # The empty stage itself is drawn (WebGL works): floor and sky differ clearly.
    assert b.std() > 0.1
    # Rendering the same page twice gives the noise floor of the comparison.
    b2 = _pixels(chromium.screenshot(without, tmp_path / "empty2.png", width=800, height=600))
    noise = (np.abs(b2 - b).max(axis=2) > 0.15).mean()
    changed = np.abs(a - b).max(axis=2) > 0.15
    # The arm covers a compact patch on top of the stand: about 2 % of the view.
    assert 0.008 < changed.mean() < 0.3, changed.mean()
    assert changed.mean() > 20 * noise + 1e-4
    rows, cols = np.nonzero(changed)
    assert rows.max() < 0.65 * a.shape[0]  # above the stand's foot, not on the floor
    assert 0.3 * a.shape[1] < cols.mean() < 0.7 * a.shape[1]
