"""The six points of an arm per frame, and following the dancer among several people.

Points (the published pipeline's numbering), pixel coordinates, image y pointing down:

====  ========  =====================================================
0     chest     the same point for both arms (OpenPose: the neck;
                MediaPipe: between the shoulders)
1     shoulder
2     elbow
3     wrist
4     hand      the mean of the detected non-thumb finger points
5     thumb     the thumb tip
====  ========  =====================================================

:class:`Keypoints` holds them for both arms of the dancer: ``xy`` shape
``(F, 2, 6, 2)`` (frame, arm 0 = left / 1 = right — the person's own left and right
— point, x/y in pixels) with NaN where a point was not detected, and ``conf`` shape
``(F, 2, 6)`` in 0..1 (0 = not detected).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

POINT_NAMES = ("chest", "shoulder", "elbow", "wrist", "hand", "thumb")
ARMS = ("left", "right")
BODY_POINTS = 4
"""The first four points come from the body; hand and thumb from the hand keypoints."""


@dataclass
class Keypoints:
    """The dancer's arm points over a clip.

    xy : ndarray, shape (F, 2, 6, 2), pixels; NaN where not detected
    conf : ndarray, shape (F, 2, 6), 0..1; 0 where not detected
    fps : frames per second of the clip
    source : where the points came from (a folder or a video file), for messages
    people : ndarray, shape (F,), int — how many people each frame showed
    image_size : (width, height) in pixels when known
    """

    xy: np.ndarray
    conf: np.ndarray
    fps: float
    source: str = "<keypoints>"
    people: np.ndarray | None = None
    image_size: tuple[int, int] | None = None

    @property
    def frames(self) -> int:
        return self.xy.shape[0]

    def times(self) -> np.ndarray:
        """Frame times, shape (F,), seconds from 0."""
        return np.arange(self.frames) / self.fps

    def arm(self, name: str) -> np.ndarray:
        """The points of one arm, shape (F, 6, 2), pixels (NaN = not detected)."""
        return self.xy[:, ARMS.index(name)]

    def missing(self, name: str) -> np.ndarray:
        """Boolean (F, 6): which points of an arm were not detected."""
        return ~np.isfinite(self.xy[:, ARMS.index(name)]).all(axis=-1)


def person_box(xy: np.ndarray, conf: np.ndarray) -> tuple[np.ndarray, float, float]:
    """``(centre (2,), size, mean confidence)`` of one person's detected points (pixels)."""
    ok = conf > 0
    if not ok.any():
        return np.array([np.nan, np.nan]), 0.0, 0.0
    pts = xy[ok]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return (lo + hi) / 2, float(np.hypot(*(hi - lo))), float(conf[ok].mean())


def select_dancer(people: list[tuple[np.ndarray, np.ndarray]], previous=None) -> int | None:
    """Index of the dancer among one frame's people, or None when she is not in it.

    ``people``: a list of ``(xy (K, 2), conf (K,))`` per person (all body keypoints).
    ``previous``: ``(centre, size)`` of the dancer in the last frame that showed her,
    or None when she is not known yet.

    Without ``previous`` the dancer is the most confident, largest person (score = mean
    confidence × size). Once she is known, the person closest to where she was (within
    half her size) is kept; when no one is that close the frame counts as missing, so
    a bystander is not followed when the dancer drops out for a moment.
    """
    if not people:
        return None
    boxes = [person_box(xy, c) for xy, c in people]
    if previous is not None:
        centre, size = previous
        dist = np.array([np.hypot(*(b[0] - centre)) if np.isfinite(b[0]).all() else np.inf for b in boxes])
        near = dist < 0.5 * size
        return int(np.argmin(np.where(near, dist, np.inf))) if near.any() else None
    scores = np.array([size * conf for _, size, conf in boxes])
    return int(np.argmax(scores)) if scores.max() > 0 else None


def follow_dancer(frames: list[list[tuple[np.ndarray, np.ndarray]]], patience: int = 30) -> list[int | None]:
    """The dancer's index in every frame (None where she was not seen); see :func:`select_dancer`.

    After ``patience`` frames in a row without her, she is looked for afresh (the most
    confident, largest person).
    """
    chosen, previous, lost = [], None, 0
    for people in frames:
        k = select_dancer(people, previous)
        chosen.append(k)
        if k is None:
            lost += 1
            if lost > patience:
                previous = None
            continue
        centre, size, _ = person_box(*people[k])
        if size > 0:
            previous, lost = (centre, size), 0
    return chosen
