"""The report in a real headless browser: its scripts run offline and it renders.

Needs Debian's chromium (``.ci/run`` installs it). Without it the test fails when ``CI`` is
set and is skipped, with the reason, otherwise.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytestmark = pytest.mark.browser


def _chromium() -> str:
    exe = shutil.which("chromium") or (
        "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None
    )
    if exe is None:
        reason = "chromium is not installed (apt-get install chromium; .ci/run does it)"
        if os.environ.get("CI"):
            pytest.fail(f"CI is set but {reason}")
        pytest.skip(reason)
    return exe


def _run(exe: str, profile: Path, *args: str) -> subprocess.CompletedProcess[bytes]:
    cmd = [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-dev-shm-usage",
        f"--user-data-dir={profile}",
        "--virtual-time-budget=5000",
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, timeout=120, check=False)


def _js_precision4(x: float) -> str:
    """JavaScript's ``Number(x).toPrecision(4)`` for 1e-6 <= |x| < 1e21 (what the page shows)."""
    digits = 4 - 1 - int(np.floor(np.log10(abs(x))))
    return f"{x:.{max(digits, 0)}f}"


def test_scripts_run_and_fill_the_margin_figure_and_the_player(
    built: Any, report_file: Path, tmp_path: Path
) -> None:
    exe = _chromium()
    out = _run(exe, tmp_path / "profile", "--dump-dom", report_file.as_uri())
    assert out.returncode == 0, out.stderr.decode(errors="replace")[-2000:]
    dom = out.stdout.decode("utf-8")
    static = report_file.read_text(encoding="utf-8")

    margin = built.solution.stability_margin
    shown = f"Stability margin B = {_js_precision4(margin)} field units/s"
    # Only the script composes this sentence: the file holds the number as JSON.
    assert shown not in static
    fig = re.search(
        r'<figure id="stability-margin"[^>]*data-ready="true"[^>]*>(.*?)</figure>', dom, re.S
    )
    assert fig is not None, "the margin figure was not filled in"
    assert shown in fig.group(1)
    assert fig.group(1).count("<rect") == 2  # optimal and constant-speed bars

    player = re.search(r'<div id="animation-player"[^>]*>', dom)
    assert player is not None
    assert 'data-ready="true"' in player.group(0)
    assert f'data-frames="{len(built.frames)}"' in player.group(0)
    body = dom[player.end() :]
    assert re.match(r'<img class="frame" alt="simulation frame" src="data:image/png;base64,', body)
    assert '<input type="range" min="0" max="8"' in body
    assert ">Play</button>" in body
    assert "frame 1/9, t = 0.0 s" in body


def test_screenshot_is_not_blank(report_file: Path, tmp_path: Path) -> None:
    from PIL import Image

    exe = _chromium()
    shot = tmp_path / "shot.png"
    out = _run(
        exe,
        tmp_path / "profile",
        f"--screenshot={shot}",
        "--window-size=1200,900",
        report_file.as_uri(),
    )
    assert out.returncode == 0, out.stderr.decode(errors="replace")[-2000:]
    with Image.open(shot) as im:
        pixels = np.asarray(im.convert("RGB"), dtype=np.float64)
    assert pixels.shape == (900, 1200, 3)
    # A blank page is one colour; the report has a dark header, tables and the margin bars.
    assert pixels.std() > 20
    dark = (pixels.mean(axis=2) < 60).mean()
    assert 0.02 < dark < 0.9
