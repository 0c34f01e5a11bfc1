"""A keypoint folder carries its frame rate (clip.yaml): fit-pose reads it, --fps still wins."""
import json
from pathlib import Path

import numpy as np
import pytest

from breathless_kit.cli import main
from breathless_kit.pose.clip import CLIP_FILE, recorded_fps
from breathless_kit.pose.media import make_openpose_clip

MEDIA = Path(__file__).resolve().parent.parent / "media"


def _times(csv):
    return np.loadtxt(csv, delimiter=",", skiprows=1)[:, 0]


def test_fit_pose_on_the_example_without_fps_uses_its_recorded_rate(tmp_path, capsys):
    # The README's example, exactly: no --fps. The truth CSV was written by the same
    # generator from its own clock (frame f at f / 25 s), independently of clip.yaml.
    assert main(["fit-pose", str(MEDIA / "pose_keypoints"), "--angles", str(tmp_path / "A.csv")]) == 0
    out = capsys.readouterr()
    assert "250 frames at 25 fps (recorded in clip.yaml)" in out.out and "assuming" not in out.err
    truth_t = np.loadtxt(MEDIA / "pose_keypoints_truth.csv", delimiter=",", skiprows=2)[:, 0]
    np.testing.assert_allclose(_times(tmp_path / "A.csv"), truth_t, atol=1e-6)
    assert recorded_fps(MEDIA / "pose_keypoints") == 25.0
    # every .json of the folder is still a frame (tools that read *.json as frames keep working)
    assert all(p.name.endswith("_keypoints.json") for p in (MEDIA / "pose_keypoints").glob("*.json"))


def test_the_flag_wins_over_the_sidecar(tmp_path, capsys):
    assert main(["fit-pose", str(MEDIA / "pose_keypoints"), "--fps", "50", "--json",
                 "--angles", str(tmp_path / "A.csv")]) == 0
    assert json.loads(capsys.readouterr().out)["fps"] == 50.0
    np.testing.assert_allclose(np.diff(_times(tmp_path / "A.csv")), 1 / 50, atol=1e-9)


def test_a_folder_without_sidecar_says_it_assumes_30(tmp_path, capsys):
    make_openpose_clip(tmp_path / "clip", seconds=2, fps=20, noise=0, bystander=False, dropouts=False)
    assert recorded_fps(tmp_path / "clip") == 20.0
    (tmp_path / "clip" / CLIP_FILE).unlink()
    assert main(["fit-pose", str(tmp_path / "clip"), "--json"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["fps"] == 30.0
    assert "no clip.yaml" in out.err and "assuming 30 fps" in out.err and "--fps" in out.err


@pytest.mark.parametrize("content, says", [
    ("fps: [25", "not readable YAML at line 1"),
    ("rate: 25", "no field 'fps'"),
    ("fps: -1", "field 'fps' must be a positive number"),
    ("fps: '25'", "field 'fps' must be a positive number"),
    ("fps: yes", "field 'fps' must be a positive number"),  # PyYAML reads yes as True
    ("fps: .nan", "field 'fps' must be a positive number"),
    ("- 25", "no field 'fps'"),
])
def test_a_bad_sidecar_is_a_clear_error(tmp_path, capsys, content, says):
    folder = tmp_path / "clip"
    make_openpose_clip(folder, seconds=2, fps=25, noise=0, bystander=False, dropouts=False)
    (folder / CLIP_FILE).write_text(content)
    assert main(["fit-pose", str(folder)]) == 2
    err = capsys.readouterr().err
    assert str(folder / CLIP_FILE) in err and says in err and "--fps" in err and "Traceback" not in err
    # the flag still works around a broken sidecar
    assert main(["fit-pose", str(folder), "--fps", "25", "--json"]) == 0
