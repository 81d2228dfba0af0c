"""persimon._io: atomic writes leave nothing behind on error and create ordinary files."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from persimon._io import atomic_write, write_json


def test_write_json_converts_numpy_and_rejects_nothing(tmp_path: Path) -> None:
    out = write_json(tmp_path / "a.json", {"x": np.arange(3), "y": np.float64(0.5), "z": np.nan})
    assert json.loads(out.read_text()) == {"x": [0, 1, 2], "y": 0.5, "z": None}


def test_failed_write_leaves_no_file(tmp_path: Path) -> None:
    def boom(p: Path) -> None:
        p.write_text("partial")
        raise RuntimeError("fails half way")

    with pytest.raises(RuntimeError):
        atomic_write(tmp_path / "b.json", boom)
    assert list(tmp_path.iterdir()) == []


def test_outputs_follow_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        out = write_json(tmp_path / "c.json", {})
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o644
