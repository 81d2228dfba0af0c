"""matplotlib is imported only when a figure is drawn (style rule 7)."""

from __future__ import annotations

import subprocess
import sys


def test_importing_persimon_and_its_figure_packages_does_not_import_matplotlib() -> None:
    code = (
        "import sys, persimon, persimon.plotting, persimon.report, persimon.demo, persimon.cli\n"
        "top = {m.split('.')[0] for m in sys.modules}\n"
        "bad = sorted(top & {'matplotlib', 'mpl_toolkits'})\n"
        "assert not bad, bad\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
