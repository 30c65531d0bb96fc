"""Render the bundled target notes with fluidsynth and the FluidR3 GM soundfont (no downloads).

    python examples/sounds/make_sounds.py        # writes the WAVs next to this script

Targets for `dirax synth-fit` (dissertation ch. 4 used web recordings, which are not
available here; spec §6.2): one note per General MIDI program, rendered by Debian's
`fluidsynth` with `/usr/share/sounds/sf2/FluidR3_GM.sf2` (package fluid-soundfont-gm), mixed
to mono, resampled to 16 kHz with soxr, cut to its length and written as 16-bit PCM through
soundfile. The MIDI file of each note is written here byte by byte (a one-track SMF: program
change, note on, note off), so nothing beyond fluidsynth is needed.
"""

from __future__ import annotations

import shutil
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import soundfile
import soxr

SOUNDFONT = Path("/usr/share/sounds/sf2/FluidR3_GM.sf2")
RATE = 16000
HERE = Path(__file__).resolve().parent

# name -> (GM program number, 0-based; MIDI note; seconds held; seconds kept)
NOTES = {
    "marimba_c4": (12, 60, 0.6, 1.5),
    "xylophone_c5": (13, 72, 0.3, 1.0),
    "oboe_a4": (68, 69, 0.9, 1.2),
    "trumpet_g4": (56, 67, 0.9, 1.2),
}


def _varlen(value: int) -> bytes:
    """A MIDI variable-length quantity."""
    out = [value & 0x7F]
    value >>= 7
    while value:
        out.append(0x80 | (value & 0x7F))
        value >>= 7
    return bytes(reversed(out))


def midi_note(program: int, note: int, held: float, velocity: int = 100) -> bytes:
    """A format-0 SMF: tempo 120 bpm (480 ticks per beat: 960 ticks per second)."""
    ticks = int(round(held * 960))
    events = (
        b"\x00\xff\x51\x03\x07\xa1\x20"  # tempo: 500000 us per beat
        + b"\x00"
        + bytes([0xC0, program])
        + b"\x00"
        + bytes([0x90, note, velocity])
        + _varlen(ticks)
        + bytes([0x80, note, 0])
        + b"\x00\xff\x2f\x00"
    )
    header = b"MThd" + struct.pack(">IHHH", 6, 0, 1, 480)
    return header + b"MTrk" + struct.pack(">I", len(events)) + events


def render(name: str, program: int, note: int, held: float, kept: float, folder: Path) -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        mid, raw = Path(tmp) / "note.mid", Path(tmp) / "note.wav"
        mid.write_bytes(midi_note(program, note, held))
        subprocess.run(
            [
                "fluidsynth",
                "-ni",
                "-q",
                "-g",
                "0.8",
                "-r",
                "44100",
                "-F",
                str(raw),
                str(SOUNDFONT),
                str(mid),
            ],
            check=True,
            capture_output=True,
        )
        audio, rate = soundfile.read(str(raw), dtype="float32", always_2d=True)
    mono = soxr.resample(audio.mean(axis=1), rate, RATE, quality="HQ")
    start = int(np.argmax(np.abs(mono) > 1e-3))  # from the onset
    clip = mono[start : start + int(kept * RATE)]
    fade = min(len(clip), int(0.02 * RATE))  # 20 ms fade-out: no click at the cut
    clip[len(clip) - fade :] *= np.linspace(1.0, 0.0, fade)
    clip = 0.9 * clip / max(1e-9, float(np.max(np.abs(clip))))
    path = folder / f"{name}.wav"
    soundfile.write(str(path), clip, RATE, subtype="PCM_16")
    return path


def main() -> int:
    if shutil.which("fluidsynth") is None or not SOUNDFONT.is_file():
        print(
            "needs Debian's fluidsynth and fluid-soundfont-gm (apt install fluidsynth "
            "fluid-soundfont-gm)",
            file=sys.stderr,
        )
        return 1
    for name, (program, note, held, kept) in NOTES.items():
        path = render(name, program, note, held, kept, HERE)
        print(f"wrote {path} ({path.stat().st_size // 1024} KB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
