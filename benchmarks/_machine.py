"""What a benchmark ran on, stored beside its figures (read by scripts/make_perf_table.py)."""

from __future__ import annotations

import datetime as dt
import os
import platform


def machine() -> dict[str, object]:
    """Platform, CPU model and count, the 1-minute load and the date (UTC)."""
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")),
                       cpu)
    except OSError:
        pass
    return {"platform": platform.platform(), "python": platform.python_version(), "cpu": cpu,
            "cpus": os.cpu_count(), "load_1min": round(os.getloadavg()[0], 1),
            "date": dt.datetime.now(dt.UTC).date().isoformat()}
