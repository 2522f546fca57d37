"""Table I's Example 1 (config ``nsdmd_timing.example1``): the ``single_integrator``
experiment rerun with each operator method, as configured and with a consistent h0.

Each run goes through :func:`pfnav.workflow.pipeline.run_experiment`; the record holds the
solver status, the runs that reach the target, collisions, predicted ``d2 v`` against
simulated ``∫ b dt`` and the quality of the method's operators
(:func:`pfnav.learning.quality.operator_quality`, on held-out samples).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from pfnav.control.feedback import FeedbackData
from pfnav.errors import InfeasibleProblemError
from pfnav.experiments.nsdmd_timing import EXPERIMENT
from pfnav.io import write_json_atomic
from pfnav.learning.operators import (
    TransferOperators,
)
from pfnav.learning.quality import operator_quality
from pfnav.program.solve import minimum_gamma, solve
from pfnav.workflow.pipeline import (
    artefacts,
    load_snapshots,
    log,
    problem_for,
    run_closed_loop,
    run_experiment,
)
from pfnav.workflow.scenario import Scenario, basis_from_config, domain_from_config, merge
from pfnav.world.dynamics import generate_snapshots, make_dynamics


def example1_config(cfg: dict, example_cfg: dict, method: str) -> dict:
    over = merge(cfg["example1"].get("overrides", {}), {"operators": {"method": method}})
    return merge(example_cfg, over)


def stage_example1(cfg: dict, example_cfg: dict, results_dir, out_json, name: str = EXPERIMENT):
    """Example 1 with each operator method, as configured and with a consistent h0.

    ``as_configured``: :func:`pfnav.workflow.pipeline.run_experiment` with only the method changed.
    ``consistent_h0``: the same operators, with the coefficients of h0 fitted nonnegative
    (``initial_fit: nonnegative``) and set to zero on the blocked (obstacle) centres, at
    the configured gamma and without the gamma constraint. Why: the L2 projection of the
    indicator h0 rings, leaving small coefficients (about 1e-3) on centres inside the
    obstacle and negative ones near the edges. With ``v = w = 0`` on blocked centres, the
    Liouville rows of centres deep inside the obstacle can only be balanced by long-range
    generator entries; A-NSDMD's dense generators have them (as numerical cancellation),
    NSDMD's local, positive ones do not, so the program as configured has no solution
    for any gamma.
    """
    out = {}
    for method in cfg["example1"]["methods"]:
        ecfg = example1_config(cfg, example_cfg, method)
        folder = Path(results_dir) / f"example1_{method}"
        runs = _example1_configured(ecfg, folder, f"{name}/example1_{method}")
        runs += _example1_consistent(ecfg, folder)
        out[method] = {"runs": runs, "quality": _example1_quality(ecfg, folder)}
        for r in runs:
            log(
                name,
                f"example 1, {method}, {r['variant']}, gamma {r['gamma']}: {r['status']}"
                + (f", {r['n_reached']}/{r['n_trajectories']} reached" if "n_reached" in r else ""),
            )
    record = {"gamma": example_cfg["program"].get("gamma"), "methods": out}
    write_json_atomic(out_json, record)
    return record


def _closed_loop_record(summary: dict) -> dict:
    keys = (
        "n_trajectories",
        "n_reached",
        "n_collided",
        "traversability_predicted",
        "traversability_simulated",
        "traversability_relative_error",
    )
    return {k: summary[k] for k in keys}


def _example1_configured(ecfg: dict, folder: Path, name: str) -> list[dict]:
    gamma = ecfg["program"].get("gamma")
    try:
        summary = run_experiment(ecfg, folder, name)
    except InfeasibleProblemError as exc:
        sc = Scenario.from_config(ecfg, "single_integrator")
        ops = TransferOperators.load(artefacts(folder)["operators"])
        low = minimum_gamma(problem_for(ecfg, sc, ops), ecfg["program"].get("solver", "CLARABEL"))
        return [
            {
                "variant": "as configured",
                "gamma": gamma,
                "status": exc.status,
                "min_gamma": low,
                "message": str(exc),
            }
        ]
    runs = [
        {
            "variant": "as configured",
            "gamma": gamma,
            "status": summary["solver_status"],
            **_closed_loop_record(summary),
        }
    ]
    if "unconstrained" in summary:
        free = summary["unconstrained"]
        runs.append(
            {
                "variant": "as configured",
                "gamma": None,
                "status": free["solver_status"],
                **_closed_loop_record(free),
            }
        )
    return runs


def _example1_consistent(ecfg: dict, folder: Path) -> list[dict]:
    cfg = merge(ecfg, {"program": {"initial_fit": "nonnegative"}})
    solver = cfg["program"].get("solver", "CLARABEL")
    sc = Scenario.from_config(cfg, "single_integrator")
    ops = TransferOperators.load(artefacts(folder)["operators"])
    runs = []
    for gamma in (cfg["program"].get("gamma"), None):
        problem = problem_for(cfg, sc, ops, gamma=gamma)
        m = problem.m.copy()
        m[~problem.active_mask] = 0.0  # h0 has no mass in the (inflated) obstacle
        problem = dataclasses.replace(problem, m=m)
        sol = solve(problem, solver=solver)
        run = {"variant": "consistent h0", "gamma": gamma, "status": sol.status}
        if sol.success:
            res = run_closed_loop(cfg, sc, FeedbackData.of(sol, problem))
            summ = res.summary()
            pred, sim = sol.traversability, summ["traversability_simulated"]
            run.update(
                n_trajectories=summ["n_trajectories"],
                n_reached=summ["n_reached"],
                n_collided=summ["n_collided"],
                traversability_predicted=pred,
                traversability_simulated=sim,
                traversability_relative_error=abs(sim - pred) / pred if pred > 0 else None,
            )
        elif gamma is not None:
            run["min_gamma"] = minimum_gamma(problem, solver)
        runs.append(run)
    return runs


def _example1_quality(ecfg: dict, folder: Path) -> dict:
    dyn = make_dynamics(ecfg["dynamics"])
    basis = basis_from_config(ecfg, domain_from_config(ecfg, dyn))
    a = artefacts(folder)
    data = load_snapshots(a["snapshots"])
    ops = TransferOperators.load(a["operators"])
    holdout = generate_snapshots(
        dyn,
        basis.domain,
        20000,
        float(ecfg["data"]["dt"]),
        int(ecfg["seed"]) + 1,
        ecfg["data"].get("sampling", "sobol"),
    )
    return operator_quality(basis, data, ops.pf, holdout)
