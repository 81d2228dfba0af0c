"""scripts/robustness_study.py runs and shows bounded (0.9 B) vs growing (1.1 B) fields."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "robustness_study.py"


@pytest.mark.skipif(not SCRIPT.exists(), reason="source checkout only")
def test_robustness_study_bounded_below_and_growing_above_the_margin() -> None:
    out = subprocess.run([sys.executable, str(SCRIPT), "--laps", "40"], capture_output=True,
                         text=True, check=True, timeout=120).stdout
    slopes = [float(x) for x in re.findall(r"binding-point slope over the second half: "
                                           r"([-+0-9.e]+) /s", out)]
    predicted = [float(x) for x in re.findall(r"predicted max\(0, e - B\) = ([-+0-9.e]+)", out)]
    assert len(slopes) == 2
    assert abs(slopes[0]) < 1e-9  # 0.9 B: periodic at the lap ends, no drift
    assert slopes[1] == pytest.approx(predicted[1], rel=1e-6)  # 1.1 B: grows at e - B
    assert "(bounded)" in out
    assert "(grows)" in out
