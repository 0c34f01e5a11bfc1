"""Tempo and beats of a song: load it, track its beats with librosa, hand back a beat grid.

:func:`track_beats` returns a :class:`BeatGrid` (tempo in BPM, beat times in seconds, the
song's duration, and the tempo segments when the tempo changes). It runs librosa's onset
envelope and dynamic-programming beat tracker offline, with three choices of the kit's own
on top, each there because the plain defaults miss the tests' tolerances:

- the onset envelope is taken below 3 kHz at a 5.8 ms hop: the beat lives in the kick and
  snare, while hi-hats on eighth notes pull a full-band envelope to double time;
- the tempo is chosen from librosa's tempogram by the kit (the *fastest* strong periodicity
  between 50 and 210 BPM, read between integer lags so a tempo that falls between two
  lags is not split in half), then handed to librosa's beat tracker, per frame when the
  tempo changes;
- each tracked beat is moved onto the sharpest rise of the audio's envelope within 25 ms
  (librosa's frames are coarser than the 20 ms the kit promises), and the tempo is
  read from the beats themselves (a least-squares line through them), not from the lag grid.

librosa imports slowly (numba), so it is imported inside the functions: ``import
breathless_kit`` stays fast. Nothing is downloaded (librosa's example data is never used).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import UserError

RATE = 22050          # librosa's usual analysis rate: enough for beats, half the memory of 44.1 kHz
HOP = 128             # 5.8 ms frames
MAX_SECONDS = 3600.0  # longest song analysed (bounded memory: 1 h at 22 050 Hz float32 is 318 MB)
BPM_RANGE = (50.0, 210.0)


class NoBeatError(UserError):
    """A song in which no beat can be found (silence, a held chord)."""


@dataclass
class BeatGrid:
    """The beats of a song. ``bpm``: its (main) tempo; ``beats``: beat times in s; ``duration`` in s.

    ``segments``: ``[(start_s, bpm), ...]`` where the tempo holds (one entry when it never changes).
    """

    bpm: float
    beats: np.ndarray
    duration: float
    segments: list = field(default_factory=list)
    source: str = ""

    def next_beat(self, t: float, min_lead: float = 0.0) -> float | None:
        """The first beat at or after ``t + min_lead`` (s), or None when the song has no beat left."""
        i = int(np.searchsorted(self.beats, t + min_lead - 1e-9))
        return float(self.beats[i]) if i < len(self.beats) else None

    def to_json(self) -> dict:
        return {"bpm": round(float(self.bpm), 3), "beats": [round(float(b), 4) for b in self.beats],
                "duration": round(float(self.duration), 4),
                "segments": [{"start": round(float(s), 4), "bpm": round(float(b), 3)} for s, b in self.segments]}


def load_audio(path, sr: int | None = RATE) -> tuple[np.ndarray, int]:
    """``(y, sr)``: the song at ``path`` as mono float32, resampled to ``sr`` (None: the file's own rate).

    Reads WAV, FLAC, OGG and the other formats libsndfile knows, block by block (memory stays the
    size of the mono result). Raises :class:`UserError` naming the file when it is missing,
    unreadable, empty or longer than an hour.
    """
    import soundfile  # comes with librosa

    p = Path(path)
    if not p.is_file():
        raise UserError(f"{p}: no such audio file; give the path of a WAV (or FLAC/OGG) song")
    try:
        info = soundfile.info(str(p))
    except Exception as e:  # libsndfile's message says what is wrong with the file
        raise UserError(f"{p}: not a readable audio file ({str(e).strip() or type(e).__name__}); "
                        "export it as WAV, FLAC or OGG") from None
    if info.frames <= 0 or info.samplerate <= 0:
        raise UserError(f"{p}: the audio file holds no samples")
    if info.frames / info.samplerate > MAX_SECONDS:
        raise UserError(f"{p}: {info.frames / info.samplerate / 60:.0f} minutes of audio; songs up to "
                        f"{MAX_SECONDS / 60:.0f} minutes are analysed: cut it into cues")
    target = info.samplerate if sr is None else int(sr)
    resampler = None
    if target != info.samplerate:
        import soxr  # comes with librosa

        resampler = soxr.ResampleStream(info.samplerate, target, 1, dtype="float32", quality="HQ")
    parts = []
    try:
        with soundfile.SoundFile(str(p)) as f:
            for block in f.blocks(blocksize=1 << 16, dtype="float32", always_2d=True):
                mono = block.mean(axis=1, dtype=np.float32)
                parts.append(resampler.resample_chunk(mono) if resampler else mono)
            if resampler:
                parts.append(resampler.resample_chunk(np.zeros(0, np.float32), last=True))
    except RuntimeError as e:
        raise UserError(f"{p}: the audio could not be decoded ({e}); export it again as WAV") from None
    y = np.concatenate(parts).astype(np.float32, copy=False) if parts else np.zeros(0, np.float32)
    return y, target


def _onset_envelope(y: np.ndarray, sr: int) -> np.ndarray:
    import librosa

    return librosa.onset.onset_strength(y=y, sr=sr, hop_length=HOP, n_fft=1024, fmax=3000.0)


def _tempogram(env: np.ndarray, sr: int, seconds: float) -> np.ndarray:
    import librosa

    win = int(round(seconds * sr / HOP))
    return librosa.feature.tempogram(onset_envelope=env, sr=sr, hop_length=HOP, win_length=win)


def _pick_tempo(ac: np.ndarray, sr: int, strong: float = 0.8) -> float:
    """The fastest tempo in :data:`BPM_RANGE` whose autocorrelation ``ac`` (over lags) is ≥ ``strong`` × the best.

    A beat grid that is too slow leaves every other onset off the grid, which shows as a strong
    periodicity at a faster tempo; the fastest strong one is the beat. Values are read between
    integer lags (the larger of the two neighbours), so a tempo between two lags counts whole.
    """
    bpms = np.exp(np.linspace(np.log(BPM_RANGE[0]), np.log(BPM_RANGE[1]), 1200))
    lags = 60.0 * sr / HOP / bpms
    lo, hi = np.floor(lags).astype(int), np.ceil(lags).astype(int)
    hi = np.minimum(hi, len(ac) - 1)
    lo = np.minimum(lo, len(ac) - 1)
    val = np.maximum(ac[lo], ac[hi])
    # local maxima over the grid, then the fastest that is strong enough
    peak = np.r_[False, (val[1:-1] >= val[:-2]) & (val[1:-1] >= val[2:]), False]
    best = val.max()
    if not np.isfinite(best) or best <= 0:
        return float("nan")
    ok = np.flatnonzero(peak & (val >= strong * best))
    if not len(ok):
        ok = np.array([int(np.argmax(val))])
    i = ok[-1]
    # within the peak's plateau (split lags), take the lag-weighted centre
    j = np.flatnonzero(np.abs(np.log(bpms / bpms[i])) < 0.03)
    w = val[j] ** 4
    return float(np.exp(np.sum(w * np.log(bpms[j])) / np.sum(w)))


def _refine(y: np.ndarray, sr: int, beats: np.ndarray, reach: float = 0.025) -> np.ndarray:
    """Move each beat to the sharpest rise of the 1 ms energy envelope within ``reach`` s (if one is clear)."""
    step = max(1, sr // 1000)
    n = len(y) // step
    if n < 3:
        return beats
    energy = np.sqrt(np.mean(y[: n * step].astype(np.float64).reshape(n, step) ** 2, axis=1))
    kernel = np.hanning(5)
    env = np.log1p(1000.0 * np.convolve(energy, kernel / kernel.sum(), mode="same"))
    rise = np.diff(env, prepend=env[0])
    r = int(reach * 1000)
    floor = np.median(np.abs(rise)) * 5 + 1e-9
    out = beats.copy()
    for k, b in enumerate(beats):
        c = int(round(b * 1000))
        a, z = max(0, c - r), min(n, c + r + 1)
        if z - a < 3:
            continue
        i = a + int(np.argmax(rise[a:z]))
        if rise[i] > floor:
            # the onset is where the rise starts: step back to the foot of the slope
            while i > a and rise[i - 1] > 0.25 * rise[i]:
                i -= 1
            out[k] = i * step / sr
    return out


def _segments(beats: np.ndarray, tol: float = 0.04) -> list[tuple[float, float]]:
    """Piecewise-constant tempo from the beat times: a new segment where the interval changes by > ``tol``."""
    if len(beats) < 2:
        return []
    iv = np.diff(beats)
    segs, start = [], 0
    for k in range(1, len(iv) + 1):
        window = iv[start:k]
        if k == len(iv) or (abs(iv[k] - np.median(window)) > tol * np.median(window)
                            and (k + 1 >= len(iv) or abs(iv[k + 1] - np.median(window)) > tol * np.median(window))):
            segs.append((start, k))
            start = k
    out = []
    for a, z in segs:
        t = beats[a:z + 1]
        if len(t) >= 2:
            slope = np.polyfit(np.arange(len(t)), t, 1)[0]
            out.append((float(beats[a]), 60.0 / slope))
    # merge neighbours that agree within 1 %
    merged = []
    for s, b in out:
        if merged and abs(b - merged[-1][1]) < 0.01 * b:
            continue
        merged.append((s, b))
    merged[0] = (0.0, merged[0][1])
    return merged


def track_beats(song, *, strong: float = 0.8) -> BeatGrid:
    """The beat grid of ``song``: a path (WAV/FLAC/OGG) or ``(y, sr)`` (mono float samples).

    Raises :class:`NoBeatError` (a :class:`UserError`) when there is no beat to find (silence,
    a held chord, under 2 s of audio).
    """
    import librosa

    if isinstance(song, (str, Path)):
        y, sr = load_audio(song)
        name = str(song)
    else:
        y, sr = song
        y = np.asarray(y, dtype=np.float32)
        if y.ndim == 2:
            y = y.mean(axis=0 if y.shape[0] < y.shape[1] else 1)
        if sr != RATE:
            y, sr = librosa.resample(y, orig_sr=sr, target_sr=RATE), RATE
        name = "audio"
    duration = len(y) / sr
    no_beat = f"{name}: no beat found ({duration:.1f} s of audio"
    if duration < 2.0:
        raise NoBeatError(f"{no_beat}; at least 2 s are needed to hear a tempo)")
    if not np.all(np.isfinite(y)) or np.max(np.abs(y)) < 1e-4:
        raise NoBeatError(f"{no_beat}, silent); give it a song with a pulse, or drop sync:beat / beats")
    env = _onset_envelope(y, sr)
    if env.max() <= 0 or np.count_nonzero(env > 0.1 * env.max()) < 3:
        raise NoBeatError(f"{no_beat} without onsets); give it a song with a pulse, or drop sync:beat / beats")
    tg = _tempogram(env, sr, min(8.0, duration))
    bpm = _pick_tempo(tg.mean(axis=1), sr, strong)
    if not np.isfinite(bpm):
        raise NoBeatError(f"{no_beat} without a steady pulse); give it a song with a pulse")
    # a per-frame tempo (local windows) where the song changes tempo, the global one otherwise
    local = _tempogram(env, sr, min(4.0, duration))
    step = max(1, local.shape[1] // 400)
    frames = np.arange(0, local.shape[1], step)
    per = np.array([_pick_tempo(local[:, i], sr, strong) for i in frames])
    per = np.where(np.isfinite(per), per, bpm)
    if np.max(np.abs(np.log2(per / bpm))) > 0.06:
        from scipy.ndimage import median_filter

        per = median_filter(per, size=max(1, int(4.0 * sr / HOP / step)) | 1, mode="nearest")
        tempo_arg = np.interp(np.arange(local.shape[1]), frames, per)[: len(env)]
    else:
        tempo_arg = bpm
    _, frames_b = librosa.beat.beat_track(onset_envelope=env, sr=sr, hop_length=HOP, bpm=tempo_arg,
                                          units="frames", tightness=400)
    beats = librosa.frames_to_time(frames_b, sr=sr, hop_length=HOP)
    if len(beats) < 3:
        raise NoBeatError(f"{no_beat}: fewer than 3 beats); give it a song with a pulse")
    beats = _refine(y, sr, beats)
    beats = np.unique(np.round(beats, 4))
    segs = _segments(beats)
    if not segs:
        raise NoBeatError(f"{no_beat}: the beats found do not keep a tempo)")
    # the main tempo: the segment that holds the most beats
    spans = [np.count_nonzero((beats >= s) & (beats < (segs[i + 1][0] if i + 1 < len(segs) else np.inf)))
             for i, (s, _) in enumerate(segs)]
    main = segs[int(np.argmax(spans))][1]
    return BeatGrid(bpm=float(main), beats=beats, duration=float(duration), segments=segs, source=name)
