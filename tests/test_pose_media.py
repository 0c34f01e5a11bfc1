"""The committed ``media/`` is what its generators make, and fit-pose reads its known angles."""
from pathlib import Path

import numpy as np

from breathless_kit.cli import main
from breathless_kit.pose.media import regenerate

MEDIA = Path(__file__).resolve().parent.parent / "media"


def _frames(path):
    import cv2

    cap = cv2.VideoCapture(str(path))
    frames = []
    ok, frame = cap.read()
    while ok:
        frames.append(frame.astype(np.int16))
        ok, frame = cap.read()
    cap.release()
    return np.array(frames)


def test_committed_media_regenerates(tmp_path):
    regenerate(tmp_path)
    committed = sorted(p.name for p in (MEDIA / "pose_keypoints").iterdir())
    assert committed == sorted(p.name for p in (tmp_path / "pose_keypoints").iterdir())
    for name in committed:
        assert (tmp_path / "pose_keypoints" / name).read_bytes() == (MEDIA / "pose_keypoints" / name).read_bytes(), name
    assert (tmp_path / "pose_keypoints_truth.csv").read_bytes() == (MEDIA / "pose_keypoints_truth.csv").read_bytes()
    made, ours = _frames(tmp_path / "astronaut_clip.mp4"), _frames(MEDIA / "astronaut_clip.mp4")
    assert made.shape == ours.shape and made.shape[1:] == (480, 640, 3)
    assert np.abs(made - ours).mean() < 2.0  # the same pictures (an encoder may differ by a bit)


def test_angles_csv_of_the_committed_folder_matches_its_truth(tmp_path):
    a_csv = tmp_path / "A.csv"
    assert main(["fit-pose", str(MEDIA / "pose_keypoints"), "--fps", "25", "--angles", str(a_csv)]) == 0
    assert a_csv.read_text().splitlines()[0] == "t,H1,H2,H3,H4"
    got = np.loadtxt(a_csv, delimiter=",", skiprows=1)
    truth = np.loadtxt(MEDIA / "pose_keypoints_truth.csv", delimiter=",", skiprows=2)
    assert got.shape == (len(truth), 5)  # one row per frame, dropped frames filled
    np.testing.assert_allclose(got[:, 0], truth[:, 0], atol=1e-6)
    seen = truth[:, -1] == 0
    err = got[seen, 1:5] - truth[seen, 2:6]
    err = (err + np.pi) % (2 * np.pi) - np.pi  # the same angle, whichever turn unwrap chose
    # pixel noise σ 0.7 px on segments of 22–95 px: a few hundredths of a radian, more for the hand
    assert np.all(np.sqrt(np.mean(err ** 2, axis=0)) < 0.06) and np.abs(err).max() < 0.25
