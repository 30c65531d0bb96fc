"""WAV I/O of synth fits: soundfile in and out, soxr resampling, 16-bit PCM, levels."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import soundfile

from dirax.audio import wav

SOUNDS = Path(__file__).resolve().parents[2] / "examples" / "sounds"


def tone(rate, seconds=0.5, freq=440.0, amp=0.3):
    t = np.arange(int(rate * seconds)) / rate
    return (amp * np.sin(2 * np.pi * freq * t)).astype(np.float32)


def test_round_trip_16_bit(tmp_path):
    path = wav.write_wav(tmp_path / "a.wav", tone(16000), 16000)
    info = soundfile.info(str(path))
    assert (info.subtype, info.samplerate, info.channels) == ("PCM_16", 16000, 1)
    back = wav.load_target(path)
    assert back.notes == () and back.rate == 16000 and len(back.audio) == 8000
    assert np.max(np.abs(back.audio)) == np.float32(wav.TARGET_PEAK)
    np.testing.assert_allclose(back.audio / back.gain, tone(16000), atol=1e-4)


def test_resampling_keeps_pitch_and_write_back_restores_rate_level_length(tmp_path):
    path = tmp_path / "hi.wav"
    soundfile.write(str(path), tone(44100, freq=1000.0), 44100, subtype="PCM_16")
    target = wav.load_target(path, 16000)
    assert len(target.audio) == 8000 and "resampled to 16000 Hz" in target.notes[0]
    spectrum = np.abs(np.fft.rfft(target.audio))
    assert abs(np.argmax(spectrum) * 16000 / len(target.audio) - 1000.0) < 3.0
    out = wav.write_like_source(tmp_path / "back.wav", target.audio, target)
    back, rate = soundfile.read(str(out))
    assert rate == 44100 and len(back) == int(0.5 * 44100)
    assert abs(np.max(np.abs(back)) - 0.3) < 0.02


def test_clipping_on_write(tmp_path):
    path = wav.write_wav(tmp_path / "loud.wav", np.array([2.0, -3.0, np.nan, 0.5]), 16000)
    back, _ = soundfile.read(str(path))
    np.testing.assert_allclose(back, [1.0, -1.0, 0.0, 0.5], atol=1e-4)


def test_bundled_sounds_are_small_16k_mono_notes():
    files = sorted(SOUNDS.glob("*.wav"))
    assert len(files) >= 3 and any(f.stem.startswith("marimba") for f in files)
    for f in files:
        info = soundfile.info(str(f))
        assert (info.samplerate, info.channels, info.subtype) == (16000, 1, "PCM_16")
        assert info.duration <= 2.0 and f.stat().st_size < 70_000
        assert wav.load_target(f).notes == ()
