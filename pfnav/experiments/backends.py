"""Every operator backend on every pipeline experiment (issue 9, item 4).

For each experiment of ``backend_comparison.experiments`` (a top-level key of the config)
and each entry of ``backend_comparison.backends`` the experiment's config is rerun with the
entry's ``operators`` section (replacing the experiment's whole) and ``program`` keys
(merged): data -> operators -> solve -> closed loop, into
``results/backends/<experiment>/<backend>/``. The paper's experiments keep the paper's
operator in their own figures where it works; this table says what each backend does on each.

:func:`stage_table` gathers the summaries into ``figures/table_backends.csv``: reached,
collided, left, predicted vs simulated, the soundness fields (lower bound, relaxation ratio,
cost ratio to fast marching), the smallest off-diagonal generator entry, seconds.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from pfnav.errors import InputError
from pfnav.io import atomic_path, read_json
from pfnav.pipeline import run_experiment
from pfnav.scenario import merge


def backend_config(experiment_cfg: Mapping, entry: Mapping) -> dict:
    """The experiment's config with the backend entry's operators and program settings."""
    unknown = sorted(set(entry) - {"operators", "program"})
    if unknown:
        raise InputError(
            f"backend_comparison entry has key {unknown[0]!r}; expected 'operators' and 'program'"
        )
    cfg = merge(dict(experiment_cfg), {"program": dict(entry.get("program") or {})})
    cfg["operators"] = dict(entry["operators"])
    # the comparison needs one solve per backend: the unconstrained rerun is the figure's
    cfg["program"]["compare_unconstrained"] = False
    return cfg


def run_backend(experiment_cfg: Mapping, entry: Mapping, results_dir, name: str) -> dict:
    """Run one experiment on one backend (every stage into ``results_dir``)."""
    return run_experiment(backend_config(experiment_cfg, entry), results_dir, name)


COLUMNS = [
    "experiment",
    "backend",
    "n_trajectories",
    "n_reached",
    "n_collided",
    "n_left",
    "predicted",
    "simulated",
    "relative_error",
    "lower_bound",
    "relaxation_ratio",
    "cost_ratio_fmm",
    "min_offdiagonal",
    "seconds",
]


def table_row(experiment: str, backend: str, results_dir) -> dict:
    d = Path(results_dir)
    s = read_json(d / "summary.json")
    with np.load(d / "operators.npz") as f:
        min_off = float(f["diag_min_offdiagonal"])
    return {
        "experiment": experiment,
        "backend": backend,
        "n_trajectories": s["n_trajectories"],
        "n_reached": s["n_reached"],
        "n_collided": s["n_collided"],
        "n_left": s["n_left_domain"],
        "predicted": s["traversability_predicted"],
        "simulated": s["traversability_simulated"],
        "relative_error": s["traversability_relative_error"],
        "lower_bound": s.get("lower_bound", float("nan")),
        "relaxation_ratio": s.get("relaxation_ratio", float("nan")),
        "cost_ratio_fmm": s.get("cost_ratio_fmm", float("nan")),
        "min_offdiagonal": min_off,
        "seconds": s["seconds"]["total"],
    }


def stage_table(runs: Sequence[tuple[str, str, str]], out_csv) -> pd.DataFrame:
    """``runs``: (experiment, backend, results_dir) triples; writes the CSV atomically."""
    table = pd.DataFrame([table_row(e, b, d) for e, b, d in runs], columns=COLUMNS)
    with atomic_path(out_csv, ".csv") as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")
    return table
