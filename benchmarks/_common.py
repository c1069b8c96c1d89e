"""Helpers shared by the benchmark scripts: machine description and table output."""

from __future__ import annotations

import platform
import statistics
from pathlib import Path


def machine() -> str:
    """One line naming the processor, core count, Python and numpy."""
    import numpy as np

    model = platform.processor() or "unknown cpu"
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    import os

    return (
        f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"numpy {np.__version__}, {platform.system()} {platform.release()}"
    )


def median(values: list[float]) -> float:
    return float(statistics.median(values))
