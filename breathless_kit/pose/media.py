"""Generators for ``media/``: inputs the project makes itself (nothing downloads).

- :func:`make_openpose_clip` — an OpenPose ``--write_json`` folder of a dancer whose arm
  angles are known exactly (sums of sinusoids, optional pixel noise, dropouts, a
  bystander), its frame rate in ``clip.yaml`` (:mod:`.clip`), plus the truth.
- :func:`make_astronaut_clip` — a short video of a real photo of a person (scikit-image's
  ``astronaut``, shipped inside the wheel) panned, zoomed and turned by a known transform.
- :func:`regenerate` — rewrites the committed ``media/`` files:
  ``python -m breathless_kit.pose.media media``.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .clip import write_clip_info
from .keypoints import ARMS

SEGMENTS = (60.0, 95.0, 85.0, 28.0, 22.0)
"""Pixel lengths: chest–shoulder, upper arm, forearm, wrist–hand, wrist–thumb."""

# Known motion per arm: H_0 centre and, for H_0..H_4, (offset, [(amp, freq Hz, phase)]).
# H_1..H_3 are relative angles, H_0 and H_4 absolute (see .angles). The right arm
# (the person's right, on the image's left) dances; the left one moves less.
REHEARSAL = {
    "right": [(math.pi, [(0.04, 0.7, 0.0)]),
              (-0.7, [(0.45, 0.25, 0.0), (0.15, 0.5, 1.0)]),
              (-0.9, [(0.40, 0.25, 0.8)]),
              (-0.2, [(0.30, 0.5, 0.0)]),
              (1.9, [(0.40, 0.2, 0.3)])],
    "left": [(0.0, [(0.04, 0.7, 0.0)]),
             (0.8, [(0.10, 0.25, 0.0)]),
             (0.8, [(0.08, 0.25, 0.5)]),
             (0.2, [(0.05, 0.5, 0.0)]),
             (1.3, [(0.05, 0.2, 0.0)])],
}


def rehearsal_angles(t: np.ndarray, arm: str = "right", motion=None) -> np.ndarray:
    """The known angles H_0..H_4 of a rehearsal at times ``t`` (s): shape (F, 5) rad."""
    spec = (motion or REHEARSAL)[arm]
    H = np.empty((len(t), 5))
    for j, (offset, terms) in enumerate(spec):
        H[:, j] = offset + sum(a * np.cos(2 * math.pi * f * t + p) for a, f, p in terms)
    return H


def arm_from_angles(chest: np.ndarray, H: np.ndarray, lengths=SEGMENTS) -> np.ndarray:
    """The inverse of steps 1–3: points (F, 6, 2) px from a chest (F, 2) and H_0..H_4 (F, 5)."""
    absolute = np.cumsum(H[:, :4], axis=1)  # H_0, H_0+H_1, ... the segment directions
    pts = np.empty((len(H), 6, 2))
    pts[:, 0] = chest
    for j in range(4):
        d = np.stack([np.cos(absolute[:, j]), np.sin(absolute[:, j])], axis=-1)
        pts[:, j + 1] = pts[:, j] + lengths[j] * d
    pts[:, 4] = pts[:, 3] + lengths[3] * np.stack([np.cos(absolute[:, 3]), np.sin(absolute[:, 3])], -1)
    pts[:, 5] = pts[:, 3] + lengths[4] * np.stack([np.cos(H[:, 4]), np.sin(H[:, 4])], -1)
    return pts


def _hand(wrist, hand, thumb):
    """21 hand keypoints whose non-thumb fingers average exactly to ``hand``."""
    out = np.empty((21, 2))
    out[0] = wrist
    for k in range(1, 5):
        out[k] = wrist + (thumb - wrist) * k / 4
    along = hand - wrist
    along = along / (np.linalg.norm(along) or 1.0)
    across = np.array([-along[1], along[0]])
    for f, lat in enumerate((-1.5, -0.5, 0.5, 1.5)):
        for s, lon in enumerate((-6.0, -2.0, 2.0, 6.0)):
            out[5 + 4 * f + s] = hand + 4.0 * lat * across + lon * along
    return out


def _triples(xy, conf, decimals):
    a = np.column_stack([np.where(conf[:, None] > 0, xy, 0.0), conf])
    return [round(float(v), decimals) for v in a.ravel()]


def openpose_person(left: np.ndarray, right: np.ndarray, conf: float = 0.9, hands=(True, True),
                    missing=(), decimals: int = 2) -> dict:
    """One BODY_25 person: arms ``left`` / ``right`` (6, 2) px; ``missing`` lists body indices to zero."""
    body, bconf = np.zeros((25, 2)), np.zeros(25)
    neck = left[0]
    shoulder_w = np.linalg.norm(left[1] - right[1])
    body[1], body[[5, 6, 7]], body[[2, 3, 4]] = neck, left[1:4], right[1:4]
    body[0] = neck + [0, -0.9 * shoulder_w]                       # nose
    body[8] = neck + [0, 1.6 * shoulder_w]                        # mid hip
    body[12], body[9] = body[8] + [0.35 * shoulder_w, 0], body[8] - [0.35 * shoulder_w, 0]
    bconf[:10] = conf  # nose, neck, arms, hips: the legs are out of the frame
    bconf[12] = conf
    for k in missing:
        bconf[k] = 0.0
    person = {"person_id": [-1], "pose_keypoints_2d": _triples(body, bconf, decimals), "face_keypoints_2d": []}
    for arm, pts, found in (("left", left, hands[0]), ("right", right, hands[1])):
        hc = np.full(21, conf if found else 0.0)
        person[f"hand_{arm}_keypoints_2d"] = _triples(_hand(pts[3], pts[4], pts[5]), hc, decimals)
    return person


@dataclass
class ClipTruth:
    """What a generated clip really shows: t (F,) s, H (F, 2, 5) rad per arm (left, right)
    — H_0..H_4 as defined in :mod:`.angles` — and the frames where the dancer was dropped."""

    t: np.ndarray
    H: np.ndarray
    dropped: np.ndarray


def make_openpose_clip(folder, seconds: float = 10.0, fps: float = 25.0, *, noise: float = 0.7,
                       seed: int = 0, bystander: bool = True, dropouts: bool = True, hands: bool = True,
                       decimals: int = 2, motion=None, name: str = "dancer") -> ClipTruth:
    """Write an OpenPose JSON folder of a rehearsal; returns the :class:`ClipTruth`.

    ``noise``: pixel σ added to every point; ``dropouts``: a few frames without anyone,
    with the right elbow undetected and with no hands; ``bystander``: a smaller, less
    confident person walking past on the right for the middle third of the clip.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*_keypoints.json"):
        old.unlink()
    write_clip_info(folder, fps)
    rng = np.random.default_rng(seed)
    F = int(round(seconds * fps))
    t = np.arange(F) / fps
    chest = np.column_stack([300 + 12 * np.sin(2 * math.pi * 0.1 * t), np.full(F, 170.0)])
    H = np.stack([rehearsal_angles(t, arm, motion) for arm in ARMS], axis=1)
    pts = {arm: arm_from_angles(chest, H[:, a]) for a, arm in enumerate(ARMS)}
    dropped = np.zeros(F, bool)
    no_one, no_elbow, no_hands = set(), set(), set()
    if dropouts:
        no_one = set(range(F // 3, F // 3 + 3))
        no_elbow = set(range(F // 2, F // 2 + 2))
        no_hands = set(range(2 * F // 3, 2 * F // 3 + 4))
        dropped[sorted(no_one)] = True
    for f in range(F):
        people = []
        if f not in no_one:
            arms = [pts[arm][f] + rng.normal(0, noise, (6, 2)) if noise else pts[arm][f] for arm in ARMS]
            arms[1][0] = arms[0][0]  # one chest for both arms
            people.append(openpose_person(*arms, conf=0.85 + 0.1 * rng.random(), decimals=decimals,
                                          hands=(hands and f not in no_hands,) * 2,
                                          missing=(3,) if f in no_elbow else ()))
        if bystander and F // 3 <= f < 2 * F // 3:
            x = 600 - 60 * (f - F // 3) / (F // 3)
            c = np.array([x, 230.0])
            small = [arm_from_angles(c[None], rehearsal_angles(t[f:f + 1], arm, motion), lengths=[v * 0.45 for v in SEGMENTS])[0]
                     for arm in ARMS]
            people.insert(0, openpose_person(*small, conf=0.5, hands=(False, False), decimals=decimals))
        frame = {"version": 1.3, "people": people}
        (folder / f"{name}_{f:012d}_keypoints.json").write_text(json.dumps(frame, separators=(",", ":")))
    return ClipTruth(t=t, H=H, dropped=dropped)


TURN_DEG = 15.0
"""How far the astronaut clip turns the photo either way, degrees."""


def astronaut_transform(f: int, fps: float, size=(640, 480)) -> np.ndarray:
    """The 2×3 affine (photo px → frame px) of frame ``f``: a slow turn of ±TURN_DEG, zoom and pan."""
    import cv2

    t = f / fps
    angle = TURN_DEG * math.sin(2 * math.pi * 0.5 * t)      # degrees, counter-clockwise on screen
    scale = 0.88 + 0.04 * math.sin(2 * math.pi * 0.25 * t)
    M = cv2.getRotationMatrix2D((256.0, 256.0), angle, scale)
    M[:, 2] += [size[0] / 2 - 256.0 + 30 * math.sin(2 * math.pi * 0.25 * t), size[1] / 2 - 256.0]
    return M


def astronaut_rotation(f: int, fps: float) -> float:
    """Frame ``f``'s rotation in radians as image angles see it (y down): −(screen CCW angle)."""
    return -math.radians(TURN_DEG * math.sin(2 * math.pi * 0.5 * f / fps))


def make_astronaut_clip(path, seconds: float = 2.0, fps: float = 15.0, size=(640, 480)) -> Path:
    """Write the astronaut photo moved by :func:`astronaut_transform` as an mp4 (mp4v) video."""
    import cv2
    from skimage import data

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    photo = cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2BGR)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
    if not writer.isOpened():
        raise RuntimeError(f"{path}: OpenCV cannot write mp4v video here")
    for f in range(int(round(seconds * fps))):
        frame = cv2.warpAffine(photo, astronaut_transform(f, fps, size), size, flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=(60, 60, 60))
        writer.write(frame)
    writer.release()
    return path


def regenerate(media_dir="media") -> list[Path]:
    """Rewrite the committed media: the keypoint folder (+ its truth CSV) and the astronaut clip."""
    media_dir = Path(media_dir)
    truth = make_openpose_clip(media_dir / "pose_keypoints")
    rows = np.column_stack([truth.t, truth.H[:, 1], truth.dropped])
    truth_csv = media_dir / "pose_keypoints_truth.csv"
    np.savetxt(truth_csv, rows, delimiter=",", comments="", fmt="%.9g",
               header="# the right arm's exact angles (rad), H_0..H_4 as in breathless_kit.pose.angles; "
                      "dropped = no one in the frame\nt,H0,H1,H2,H3,H4,dropped")
    clip = make_astronaut_clip(media_dir / "astronaut_clip.mp4")
    return [media_dir / "pose_keypoints", truth_csv, clip]


if __name__ == "__main__":
    import sys

    for p in regenerate(sys.argv[1] if len(sys.argv) > 1 else "media"):
        print(p)
