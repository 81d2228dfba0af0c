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


def test_unwritable_target_is_an_input_error_naming_the_file(tmp_path: Path) -> None:
    # A plain file where a folder should be: mkdir fails with an OSError on every platform and
    # for root too; the caller must get one clean InputError, and nothing is left behind.
    from persimon.errors import InputError

    blocker = tmp_path / "blocker"
    blocker.write_text("")
    target = blocker / "out.json"
    with pytest.raises(InputError, match=r"cannot write the solution file .*out\.json"):
        write_json(target, {}, what="solution file")
    with pytest.raises(InputError, match="cannot write the file"):
        atomic_write(target, lambda p: p.write_text("x"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocker"]


def test_oserror_while_writing_is_an_input_error_and_leaves_nothing(tmp_path: Path) -> None:
    from persimon.errors import InputError

    def full_disk(p: Path) -> None:
        p.write_text("partial")
        raise OSError(28, "No space left on device")

    with pytest.raises(InputError, match="No space left on device"):
        atomic_write(tmp_path / "d.json", full_disk)
    assert list(tmp_path.iterdir()) == []


def test_check_writable_makes_the_folder_and_refuses_a_blocked_one(tmp_path: Path) -> None:
    from persimon._io import check_writable
    from persimon.errors import InputError

    assert check_writable(tmp_path / "a" / "b").is_dir()
    (tmp_path / "f").write_text("")
    with pytest.raises(InputError, match=r"cannot write the --csv folder .*f[/\\]x"):
        check_writable(tmp_path / "f" / "x", "--csv folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "f"]
