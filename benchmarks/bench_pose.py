"""Pose fitting speed: MediaPipe frames/s at 640×480, and filter + fit of 60 s of keypoints.

Goals: MediaPipe ≥ 25 frames/s on this 2-core machine; filtering and fitting 60 s of
keypoints in < 1 s. Baselines measured in the same run: plain OpenCV decode + resize of
the same clip, and the FFT threshold filter alone.
"""
import tempfile
import time
from pathlib import Path

import numpy as np


def _best(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bench_mediapipe(seconds: float = 4.0, fps: float = 15.0):
    import cv2

    from breathless_kit.pose.media import make_astronaut_clip
    from breathless_kit.pose.video import pose_estimator

    with tempfile.TemporaryDirectory() as tmp:
        clip = make_astronaut_clip(Path(tmp) / "clip.mp4", seconds=seconds, fps=fps)

        def frames():
            cap = cv2.VideoCapture(str(clip))
            while True:
                ok, frame = cap.read()
                if not ok:
                    break
                yield cv2.resize(frame, (640, 480))
            cap.release()

        n = sum(1 for _ in frames())
        decode = _best(lambda: [cv2.cvtColor(f, cv2.COLOR_BGR2RGB) for f in frames()])
        with pose_estimator() as pose:
            pose.process(cv2.cvtColor(next(frames()), cv2.COLOR_BGR2RGB))  # warm up the graph
            detect = _best(lambda: [pose.process(cv2.cvtColor(f, cv2.COLOR_BGR2RGB)) for f in frames()], repeat=2)
    return n, decode, detect


def bench_fit(seconds: float = 60.0, fps: float = 30.0):
    from breathless_kit.pose.filters import fft_threshold
    from breathless_kit.pose.keypoints import Keypoints
    from breathless_kit.pose.media import arm_from_angles, rehearsal_angles
    from breathless_kit.pose.pipeline import fit_pose

    t = np.arange(int(seconds * fps)) / fps
    rng = np.random.default_rng(0)
    chest = np.column_stack([300 + 12 * np.sin(2 * np.pi * 0.1 * t), np.full(t.size, 170.0)])
    arms = [arm_from_angles(chest, rehearsal_angles(t, arm)) + rng.normal(0, 0.7, (t.size, 6, 2))
            for arm in ("left", "right")]
    kp = Keypoints(xy=np.stack(arms, axis=1), conf=np.ones((t.size, 2, 6)), fps=fps)
    H = rng.normal(0, 1, (t.size, 4))
    fft = _best(lambda: fft_threshold(H), repeat=20)
    result = {}
    full = _best(lambda: result.setdefault("r", fit_pose(kp, progress=False)))
    return t.size, fft, full, result["r"]


def run():
    n, decode, detect = bench_mediapipe()
    mp_fps, dec_fps = n / detect, n / decode
    print(f"   MediaPipe pose (model_complexity=1, 640×480): {mp_fps:.1f} frames/s "
          f"({1000 * detect / n:.1f} ms/frame); goal 25 → {mp_fps / 25:.2f}× the goal")
    print(f"   baseline OpenCV decode+resize: {dec_fps:.0f} frames/s ({1000 * decode / n:.2f} ms/frame); "
          f"MediaPipe costs {detect / decode:.1f}× the decode")
    frames, fft, full, r = bench_fit()
    print(f"   filter + map + fit of 60 s ({frames} frames, 4 angles → motif): {full * 1000:.0f} ms; "
          f"goal 1000 ms → {full:.2f}× the goal (R² min {min(r.r2.values()):.3f})")
    print(f"   baseline FFT threshold alone: {fft * 1000:.2f} ms → the whole step is {full / fft:.0f}× the FFT")


if __name__ == "__main__":
    run()
