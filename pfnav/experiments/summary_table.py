"""One committed CSV per pipeline experiment from its ``results/<experiment>/summary.json``.

``results/`` is not committed, so the README's tables of Example 1 and Example 2 are
rendered (``tools/render_readme.py``) from ``figures/table_<experiment>_summary.csv``,
which the workflow rule ``table_summary`` writes with :func:`stage_summary_table`.
"""

from __future__ import annotations

import pandas as pd

from pfnav.errors import InputError
from pfnav.io import atomic_path, read_json

#: columns of the table, in order (``None`` when a run does not have the value)
COLUMNS = (
    "run",
    "gamma",
    "n_trajectories",
    "n_reached",
    "n_collided",
    "n_left_domain",
    "traversability_predicted",
    "traversability_simulated",
    "traversability_simulated_sem",
    "traversability_relative_error",
    "max_abs_u",
    "control_bound",
    "max_curvature",
    "curvature_bound",
    "mean_time",
    "mean_path_length",
    "seconds_total",
)


def summary_rows(summary: dict) -> pd.DataFrame:
    """One row for the configured run and, if it was solved, one for the run without gamma
    (``run`` = ``"gamma"`` / ``"unconstrained"``)."""
    missing = [k for k in ("n_trajectories", "traversability_predicted") if k not in summary]
    if missing:
        raise InputError(f"summary lacks {missing}; expected a pipeline summary.json")
    base = {k: summary.get(k) for k in COLUMNS}
    base["run"] = "gamma"
    base["seconds_total"] = summary.get("seconds", {}).get("total")
    rows = [base]
    if "unconstrained" in summary:
        free = {k: summary["unconstrained"].get(k) for k in COLUMNS}
        free.update(run="unconstrained", gamma=None, control_bound=summary.get("control_bound"))
        rows.append(free)
    return pd.DataFrame(rows, columns=list(COLUMNS))


def stage_summary_table(summary_json, out_csv) -> pd.DataFrame:
    table = summary_rows(read_json(summary_json))
    with atomic_path(out_csv, ".csv") as tmp:
        table.to_csv(tmp, index=False, float_format="%.10g")
    return table
