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

from pfnav.errors import InfeasibleProblemError, InputError
from pfnav.io import atomic_path, read_json, write_json_atomic
from pfnav.workflow.pipeline import run_experiment
from pfnav.workflow.scenario import merge


def backend_config(experiment_cfg: Mapping, entry: Mapping) -> dict:
    """The experiment's config with the backend entry's operators and program settings."""
    unknown = sorted(set(entry) - {"operators", "program"})
    if unknown:
        raise InputError(
            f"backend_comparison entry has key {unknown[0]!r}; expected 'operators' and 'program'"
        )
    cfg = merge(dict(experiment_cfg), {"program": dict(entry.get("program") or {})})
    cfg["operators"] = dict(entry["operators"])
    # scene_from shares the owner's operators, but here the operators are the backend's:
    # every backend run computes its own (the owner's config gives the same snapshots)
    cfg.pop("scene_from", None)
    # the comparison needs one solve per backend: the unconstrained rerun is the figure's
    cfg["program"]["compare_unconstrained"] = False
    return cfg


def run_backend(experiment_cfg: Mapping, entry: Mapping, results_dir, name: str) -> dict:
    """Run one experiment on one backend (every stage into ``results_dir``).

    A program the backend makes infeasible is a result, not a crash: its summary records
    the solver's status and message (with the smallest feasible gamma) and no closed loop.
    """
    cfg = backend_config(experiment_cfg, entry)
    try:
        return run_experiment(cfg, results_dir, name)
    except InfeasibleProblemError as err:
        summary = {
            "solver_status": err.status,
            "message": str(err),
            "n_trajectories": int(cfg["simulation"]["n_trajectories"]),
            "n_reached": 0,
            "n_collided": 0,
            "n_left_domain": 0,
            "traversability_predicted": float("nan"),
            "traversability_simulated": float("nan"),
            "traversability_relative_error": float("nan"),
            "seconds": {"total": float("nan")},
        }
        write_json_atomic(Path(results_dir) / "summary.json", summary)
        return summary


COLUMNS = [
    "experiment",
    "backend",
    "solver_status",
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
        "solver_status": s["solver_status"],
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
