"""An empty or cut-off checkpoint or whitening file is a clear dirax error naming the file,
not an EOFError / BadZipFile traceback, and the file is left as it was."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from dirax.audio import procedure
from dirax.errors import AudioError, LearnError
from dirax.learn import checkpoint as learn_checkpoint
from dirax.learn.whiten import TraceLayoutError, load_whitening


def truncated_npz() -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, a=np.arange(1000.0))
    whole = buffer.getvalue()
    assert zipfile.is_zipfile(io.BytesIO(whole))
    return whole[: len(whole) // 2]  # cut off mid-write


CONTENTS = {"empty": b"", "cut off": truncated_npz()}


@pytest.mark.parametrize("content", CONTENTS.values(), ids=CONTENTS.keys())
def test_audio_checkpoint(tmp_path, content):
    path = tmp_path / procedure.CHECKPOINT
    path.write_bytes(content)
    with pytest.raises(AudioError, match="corrupt"):
        procedure.load_checkpoint(tmp_path, {})
    assert path.read_bytes() == content


@pytest.mark.parametrize("content", CONTENTS.values(), ids=CONTENTS.keys())
def test_learn_checkpoint(tmp_path, content):
    path = tmp_path / learn_checkpoint.CHECKPOINT
    path.write_bytes(content)
    with pytest.raises(LearnError, match="not a dirax learn checkpoint"):
        learn_checkpoint.load(tmp_path, {})
    assert path.read_bytes() == content


@pytest.mark.parametrize("content", CONTENTS.values(), ids=CONTENTS.keys())
def test_whitening_file(tmp_path, content):
    path = tmp_path / "whitening.npz"
    path.write_bytes(content)
    with pytest.raises(TraceLayoutError, match="not a whitening file"):
        load_whitening(path)
    assert path.read_bytes() == content
