"""Sound files in and out of a synth fit: WAV reading, mono mix-down, resampling, 16-bit PCM.

The input side of `dx.audio.fit` and `dirax synth-fit` (and the output side of both and of
`dirax synth-render`). Reading goes through `soundfile` (libsndfile: WAV, FLAC, OGG, AIFF),
resampling through `soxr` (the SoX resampler, "HQ"), never by hand. Every change made to a
target on the way in (channels mixed down, rate converted, level normalised) is reported in
`Target.notes`, which the CLI prints; what cannot be fitted (not audio, silent, shorter than
the largest STFT window) is an `AudioError` that says what to do.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dirax.errors import AudioError

DEFAULT_RATE = 16000
SILENCE_PEAK = 1e-4  # a target whose peak stays below this (-80 dBFS) is silence
TARGET_PEAK = 0.5  # targets are scaled to this peak: the synth's gain range covers it


@dataclass(frozen=True)
class Target:
    """A target sound ready to fit: mono float32 at `rate`, peak-normalised to TARGET_PEAK.

    `source_rate` and `gain` (audio = gain x the mono mix-down at source rate) let results be
    written back at the file's own rate and level; `notes` say what was changed."""

    audio: np.ndarray
    rate: int
    source_rate: int
    gain: float
    path: str | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)
    source_frames: int = 0  # length of the file at its own rate

    @property
    def seconds(self) -> float:
        return len(self.audio) / self.rate


def read_audio(path) -> tuple[np.ndarray, int]:
    """(frames, channels) float32 and the sample rate of a sound file; AudioError when the
    file is missing or not audio."""
    import soundfile

    path = Path(path)
    if not path.is_file():
        raise AudioError(f"target {str(path)!r} does not exist; give the path of a WAV file")
    try:
        data, rate = soundfile.read(str(path), dtype="float32", always_2d=True)
    except (RuntimeError, soundfile.LibsndfileError, TypeError, ValueError) as error:
        raise AudioError(
            f"{str(path)!r} is not a sound file soundfile can read ({error}); give a WAV "
            "(or FLAC/OGG/AIFF) file, e.g. one made with `sox IN -r 16000 -c 1 OUT.wav`"
        ) from None
    return data, int(rate)


def resample(audio: np.ndarray, rate_in: int, rate_out: int) -> np.ndarray:
    """`audio` (frames[, channels]) from rate_in to rate_out with soxr's HQ filter."""
    if rate_in == rate_out:
        return np.asarray(audio, dtype=np.float32)
    import soxr

    return soxr.resample(np.asarray(audio, np.float32), rate_in, rate_out, quality="HQ")


def prepare_target(
    audio: np.ndarray,
    source_rate: int,
    rate: int = DEFAULT_RATE,
    min_samples: int = 2048,
    path: str | None = None,
) -> Target:
    """Mix down, resample to `rate`, check and peak-normalise a target (frames[, channels])."""
    name = repr(path) if path else "the target"
    audio = np.asarray(audio, dtype=np.float32)
    notes = []
    if audio.ndim == 2 and audio.shape[1] > 1:
        notes.append(
            f"{name} has {audio.shape[1]} channels; mixed down to mono (the mean of the channels)"
        )
    mono = audio.mean(axis=1) if audio.ndim == 2 else audio.reshape(-1)
    if not np.all(np.isfinite(mono)):
        raise AudioError(f"{name} holds NaN or Inf samples; repair or re-export the file")
    if source_rate != rate:
        notes.append(f"{name} is at {source_rate} Hz; resampled to {rate} Hz (soxr, HQ)")
    work = resample(mono, source_rate, rate)
    peak = float(np.max(np.abs(work))) if work.size else 0.0
    if peak < SILENCE_PEAK:
        raise AudioError(
            f"{name} is silent (peak {peak:.2g}, below {SILENCE_PEAK:g}); there is nothing to "
            "match. Give a recording of the sound, or check the file's channels and level"
        )
    if len(work) < min_samples:
        raise AudioError(
            f"{name} is {len(work)} samples ({len(work) / rate:.3f} s) at {rate} Hz, shorter "
            f"than the largest STFT window ({min_samples} samples = {min_samples / rate:.3f} "
            "s); use a longer clip (pad it with silence: `sox IN OUT pad 0 0.2`)"
        )
    gain = TARGET_PEAK / peak
    return Target(
        audio=(work * gain).astype(np.float32),
        rate=rate,
        source_rate=int(source_rate),
        gain=gain,
        path=path,
        notes=tuple(notes),
        source_frames=len(mono),
    )


def load_target(path, rate: int = DEFAULT_RATE, min_samples: int = 2048) -> Target:
    """Read a sound file as a fit target (`prepare_target`)."""
    data, source_rate = read_audio(path)
    return prepare_target(data, source_rate, rate, min_samples, path=str(path))


def write_wav(path, audio: np.ndarray, rate: int) -> Path:
    """Write mono `audio` (floats, clipped to [-1, 1]) as 16-bit PCM WAV."""
    import soundfile

    from dirax.optimize import rundir

    path = Path(path)
    samples = np.clip(np.nan_to_num(np.asarray(audio, np.float64)), -1.0, 1.0)
    # written to a file object (atomic, see rundir), so the format comes from the name here
    suffix = path.suffix[1:].upper()
    kind = suffix if suffix in soundfile.available_formats() else "WAV"
    try:
        rundir.atomic_write(
            path,
            lambda handle: soundfile.write(
                handle, samples, int(rate), subtype="PCM_16", format=kind
            ),
        )
    except (RuntimeError, soundfile.LibsndfileError) as error:
        raise AudioError(f"cannot write {str(path)!r}: {error}") from None
    return path


def write_like_source(path, audio: np.ndarray, target: Target) -> Path:
    """Write a fitted signal at the target file's own rate and level (undoing `gain`)."""
    back = resample(np.asarray(audio, np.float32) / target.gain, target.rate, target.source_rate)
    frames = target.source_frames or len(back)
    back = np.pad(back[:frames], (0, max(0, frames - len(back))))  # the file's own length
    return write_wav(path, back, target.source_rate)


__all__ = [
    "DEFAULT_RATE",
    "Target",
    "load_target",
    "prepare_target",
    "read_audio",
    "resample",
    "write_like_source",
    "write_wav",
]
