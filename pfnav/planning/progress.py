"""Progress lines of a plan: the default sink and how a stage or a baseline reads."""

from __future__ import annotations

import sys

from pfnav.baselines.grid_planners import PlannedPath
from pfnav.profiling import StageRecord


def log_stderr(message: str) -> None:
    """The default progress sink: one ``[pfnav] ...`` line on stderr."""
    print(f"[pfnav] {message}", file=sys.stderr, flush=True)


def describe_baseline(path: PlannedPath) -> str:
    """``"objective 4.219, reached; <how it ended>"`` for a progress line."""
    return (
        f"objective {path.objective:.4g}, {'reached' if path.reached else 'NOT reached'}; "
        f"{path.message}"
    )


def stage_text(record: StageRecord) -> str:
    """``"1.23 s, 0.98 s CPU, peak 456 MB"`` for a progress line."""
    return (
        f"{record.seconds:.2f} s, {record.cpu_seconds:.2f} s CPU, peak {record.peak_rss_mb:.0f} MB"
    )
