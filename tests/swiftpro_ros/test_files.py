"""Atomic writes: all or nothing, and the mode a plain open would give."""
import os
import stat

import pytest

from swiftpro_ros.files import write_atomic


def test_a_written_file_has_the_mode_the_umask_gives_and_no_temporary_is_left(tmp_path):
    old = os.umask(0o027)
    try:
        path = write_atomic(tmp_path / "out" / "calibration.yaml", "geometry: {}\n")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o640  # not mkstemp's 0600
    assert path.read_text() == "geometry: {}\n" and os.listdir(path.parent) == ["calibration.yaml"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = write_atomic(tmp_path / "data.csv", "old\n")
    with pytest.raises(TypeError):
        write_atomic(path, 12345)  # type: ignore[arg-type]
    assert path.read_text() == "old\n" and os.listdir(tmp_path) == ["data.csv"]
