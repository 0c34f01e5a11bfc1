"""Pose fitting: from a dancer's keypoints or video to a robot motif.

``fit_pose(folder, fps=30)`` or ``fit_pose(video="clip.mp4")`` (:mod:`.pipeline`) runs
the published pipeline and fits sinusoids; ``breathless fit-pose`` is the same from a
shell. Modules, in the order the data flows:

- :mod:`.openpose`, :mod:`.video` — OpenPose JSON folders / MediaPipe on a video → :class:`~.keypoints.Keypoints`
- :mod:`.keypoints` — the six points per arm; following the dancer, not a bystander
- :mod:`.angles` — steps 1–5: the angles H₁…H₄, unwrapping, gap filling, the arm choice
- :mod:`.filters` — step 6–7: the 15-tap blur, the published FFT threshold, a low-pass in Hz
- :mod:`.mapping` — step 8–9: human angles → UR5e joints (sign, scale, soft bounds), 500 Hz
- :mod:`.fit` — sinusoids per joint (FFT start, least squares), R², the motif
- :mod:`.plots`, :mod:`.media` — notebook figures; generators of the files in ``media/``
"""


def fit_pose(*args, **kwargs):
    """See :func:`breathless_kit.pose.pipeline.fit_pose` (imported on first use)."""
    from .pipeline import fit_pose as run

    return run(*args, **kwargs)
