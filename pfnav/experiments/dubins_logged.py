"""Example 2 learned from logged drives (issue 13): no designed experiments, only a log.

The data are drives of the Dubins car under a random smooth policy
(:func:`pfnav.world.dynamics.random_policy_drives`: episodes of smoothly varying random controls
started across X), as many transitions as the designed data of ``dubins`` (100 000
samples x 3 flows), written as a drive log in the documented layout
(:mod:`pfnav.learning.data`) and read back through :func:`pfnav.learning.data.load_drive_log` with its
checks. The chain's velocities come from :func:`pfnav.learning.data.local_affine_velocities`
(local linear regression of ``(y - x) / dt`` on ``[1, u]`` in each kernel window); the
program, its solve and the closed loop are the ``dubins`` ones (the generic ``solution``
stage reads the chain like any upwind model).

Centres with too little data (:func:`pfnav.learning.data.coverage`) are unknown. Until the
program takes a mask (``build_markov_problem`` belongs to the backend), they are kept out
inside the chain (:func:`pfnav.learning.markov.keep_out`,
:func:`pfnav.learning.logged_chain.upwind_from_transitions`): an unknown centre has no moves of its own, and a move
*into* it leaves the chain like a move across a face of X, so the program counts it as
lost mass (``leak_budget``, charged ``loss_penalty``). Their number and the first few are
logged and saved in ``coverage.json``. (First tried: no moves at unknown centres but
moves into them kept. The balance row of an unknown centre then forbids any inflow, and
the small drift the regression learns (up to 0.1-0.2 m/s where the car has none) made
the program infeasible: a source centre next to the top face whose drift points at an
unknown face centre can hold no mass.)

Stages (``workflow/rules/dubins_logged.smk``): :func:`stage_drive_log` ->
:func:`stage_logged_operators` -> ``pfnav.workflow.pipeline.stage_solution`` ->
``pfnav.workflow.pipeline.stage_simulation`` (its ``snapshots`` argument is the drive log, which
carries its generation time in ``seconds``) -> :func:`save_table`.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np
import pandas as pd

from pfnav.errors import InputError
from pfnav.io import atomic_path, read_json, save_npz_atomic, write_json_atomic
from pfnav.learning.data import (
    DriveLog,
    load_drive_log,
)
from pfnav.learning.logged_chain import upwind_from_transitions
from pfnav.learning.markov import MarkovGenerators
from pfnav.workflow.scenario import basis_from_config, domain_from_config, experiment_noise
from pfnav.workflow.tables import markdown_table
from pfnav.world.dynamics import Drives, make_dynamics, random_policy_drives

#: column names of the Dubins car's drive log
STATE_COLUMNS = ("x1", "x2", "heading")
CONTROL_COLUMNS = ("u1", "u2")


def drives_with_transitions(cfg: dict) -> Drives:
    """Random-policy drives (``cfg["data"]``) holding exactly ``n_transitions`` transitions.

    Episodes that leave X are cut there (:func:`pfnav.world.dynamics.random_policy_drives`), so
    20 % more episodes than ``n_transitions / n_steps`` are drawn and the drives are taken
    in order until the count is met (the last one shortened).
    """
    d = cfg["data"]
    dyn = make_dynamics(cfg["dynamics"])
    domain = domain_from_config(cfg, dyn)
    n_target, n_steps = int(d["n_transitions"]), int(d["n_steps"])
    drives = random_policy_drives(
        dyn,
        domain,
        n_episodes=int(np.ceil(1.2 * n_target / n_steps)) + 1,
        n_steps=n_steps,
        dt=float(d["dt"]),
        control_bound=d["control_bound"],
        seed=int(cfg["seed"]),
        correlation_time=float(d["correlation_time"]),
        noise=experiment_noise(cfg, d.get("noise", 0.0), domain, "data.noise"),
    )
    ep = drives.episode
    # transitions end at rows whose predecessor is in the same episode
    ends = np.concatenate([[False], ep[1:] == ep[:-1]])
    count = np.cumsum(ends)
    if count[-1] < n_target:
        raise InputError(
            f"the drives hold {int(count[-1])} transitions; expected at least {n_target} "
            "(raise data.n_steps or lower data.n_transitions)"
        )
    last = int(np.searchsorted(count, n_target))  # the row that ends transition n_target
    keep = slice(0, last + 1)
    return Drives(ep[keep], drives.t[keep], drives.states[keep], drives.controls[keep])


def stage_drive_log(cfg: dict, out, name: str = "dubins_logged") -> Drives:
    """Write the drive log (NPZ, the documented layout, plus ``seconds``)."""
    from pfnav.workflow.pipeline import log

    t0 = time.perf_counter()
    drives = drives_with_transitions(cfg)
    seconds = time.perf_counter() - t0
    cols = DriveLog(drives.episode, drives.t, drives.states, drives.controls).columns(
        STATE_COLUMNS, CONTROL_COLUMNS
    )
    save_npz_atomic(out, **cols, seconds=seconds)
    log(
        name,
        f"drive log: {drives.n_transitions} transitions in {len(np.unique(drives.episode))} "
        f"episodes ({seconds:.2f} s)",
    )
    return drives


def stage_logged_operators(
    cfg: dict, drive_log, out, out_coverage, name: str = "dubins_logged"
) -> MarkovGenerators:
    """Read the log, learn the chain; write ``operators.npz`` and ``coverage.json``."""
    from pfnav.workflow.pipeline import log

    dyn = make_dynamics(cfg["dynamics"])
    domain = domain_from_config(cfg, dyn)
    basis = basis_from_config(cfg, domain)
    o = cfg["operators"]
    tr = load_drive_log(drive_log, STATE_COLUMNS, CONTROL_COLUMNS, domain)
    model, cov = upwind_from_transitions(
        basis,
        tr,
        float(o["bandwidth"]),
        o.get("stencil", "diagonal"),
        float(o["min_samples"]),
        bool(o.get("diffusion", False)),
    )
    bad = np.flatnonzero(~cov.covered)
    record = {
        "n_transitions": tr.n_transitions,
        "n_centres": int(basis.size),
        "n_uncovered": cov.n_uncovered,
        "min_samples": cov.min_samples,
        "min_spread": cov.min_spread,
        "effective_samples_quantiles": dict(
            zip(
                ("min", "p05", "median", "max"),
                np.quantile(cov.effective_samples, [0, 0.05, 0.5, 1]).tolist(),
                strict=True,
            )
        ),
        "uncovered": [
            {
                "centre": basis.centres[k].tolist(),
                "effective_samples": float(cov.effective_samples[k]),
                "control_spread": float(cov.control_spread[k]),
            }
            for k in bad
        ],
    }
    write_json_atomic(out_coverage, record)
    model.save(out)
    log(name, cov.report(basis).splitlines()[0])
    log(
        name,
        f"operators: upwind chain from {tr.n_transitions} logged transitions by local "
        f"regression, max speed {model.diagnostics['max_speed']:.3g} "
        f"({model.diagnostics['seconds']:.2f} s)",
    )
    return model


def summary_table(results_dirs: Mapping[str, object]) -> pd.DataFrame:
    """The ``dubins`` summary numbers, one row per run (designed data vs the log)."""
    from pathlib import Path

    rows = {}
    for run, d in results_dirs.items():
        s = read_json(Path(d) / "summary.json")
        rows[run] = {
            "starts": s["n_trajectories"],
            "reached": s["n_reached"],
            "collided": s["n_collided"],
            "left domain": s["n_left_domain"],
            "max |u|": s["max_abs_u"],
            "int b dt predicted": s["traversability_predicted"],
            "int b dt simulated": s["traversability_simulated"],
            "relative error": s["traversability_relative_error"],
            "time simulated [s]": s["mean_time"],
            "mean int b ds": s["mean_int_b_ds"],
            "data [s]": s["seconds"]["snapshots"],
            "operators [s]": s["seconds"]["operators"],
            "solve [s]": s["seconds"]["solve"],
        }
        cov = Path(d) / "coverage.json"
        if cov.exists():
            rows[run]["uncovered centres"] = read_json(cov)["n_uncovered"]
    return pd.DataFrame(rows).T


def summary_markdown(table: pd.DataFrame) -> str:
    """A pipe table of ``table`` (index as the first column), numbers to 4 significant digits."""

    def cell(v):
        if isinstance(v, float | np.floating):
            return "-" if np.isnan(v) else f"{v:.4g}"
        return str(v).replace("|", "\\|")  # a literal bar, not a column break

    return markdown_table(
        ["", *(cell(c) for c in table.columns)],
        ([idx, *map(cell, row.tolist())] for idx, row in table.iterrows()),
    )


def save_table(results_dirs: Mapping[str, object], out_csv, out_md) -> pd.DataFrame:
    table = summary_table(results_dirs)
    with atomic_path(out_csv, ".csv") as tmp:
        table.to_csv(tmp)
    with atomic_path(out_md, ".md") as tmp:
        tmp.write_text(summary_markdown(table))
    return table
