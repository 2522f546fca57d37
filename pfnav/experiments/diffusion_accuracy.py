"""The diffusion learned back from noisy drive logs against the true ``s(x)^2 / 2`` (issue 22).

For each case of ``diffusion_accuracy.cases`` (a noise model, :mod:`pfnav.world.noise`:
constant, or rising with the terrain's roughness) and each log size of
``diffusion_accuracy.n_transitions``, the drives of the scene of
``diffusion_accuracy.experiment`` (random-policy drives,
:func:`pfnav.experiments.dubins_logged.drives_with_transitions`, the log's noise replaced by
the case's) are learned back per centre with
:func:`pfnav.learning.data.diffusion_from_transitions` (window ``bandwidth`` x sigma) and compared
with :func:`pfnav.learning.diffusion.true_diffusion` over the *interior* centres: covered by the
data (:func:`pfnav.learning.data.coverage`) and ``interior_layers`` grid layers inside every face
(a drive that leaves X is cut, so the windows on the faces see truncated steps). Per row:
the median relative error ``|D - s(c_k)^2 / 2| / (s(c_k)^2 / 2)`` over centres and
coordinates (per coordinate too), its median sign (the bias), the 90 % quantile, the
window's median effective samples, and, for a terrain case, the learned ``D`` on the
roughest quarter of the centres over that on the smoothest quarter (the profile must rise).

Run by ``benchmarks/bench_diffusion.py`` (full size, recorded in docs/benchmarks.md) and
``tests/world/test_noise_models.py`` (a small configuration).
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np
import pandas as pd

from pfnav.errors import InputError
from pfnav.learning.data import Transitions, coverage, diffusion_from_transitions
from pfnav.learning.diffusion import diffusion_errors, interior_centres, true_diffusion
from pfnav.workflow.scenario import basis_from_config, domain_from_config, experiment_noise, merge
from pfnav.world.dynamics import Drives, make_dynamics
from pfnav.world.noise import TerrainNoise


def drive_transitions(drives: Drives, domain) -> Transitions:
    """The transitions of ``drives``: consecutive rows of one episode (as
    :func:`pfnav.learning.data.load_drive_log` reads them from a file)."""
    same = drives.episode[1:] == drives.episode[:-1]
    x, y = drives.states[:-1][same], drives.states[1:][same]
    return Transitions(
        x=domain.wrap(x), u=drives.controls[:-1][same], y=domain.wrap(y), dt=np.diff(drives.t)[same]
    )


def case_config(cfg: dict, experiment: str, noise, n_transitions: int, seed: int) -> dict:
    """The experiment's config with the log's noise, size and seed replaced."""
    if experiment not in cfg:
        raise InputError(f"diffusion_accuracy.experiment={experiment!r} is not a config section")
    return merge(
        cfg[experiment],
        {"seed": int(seed), "data": {"noise": noise, "n_transitions": n_transitions}},
    )


def measure_case(exp_cfg: dict, bandwidth: float, interior_layers: int) -> dict:
    """Learn the diffusion from the drives of ``exp_cfg`` and compare it with the truth.

    Returns
    -------
    dict
        The row of :func:`accuracy_table` (without its case label) plus ``learned`` and
        ``true`` (``(P, n)`` arrays) and the ``mask`` of compared centres ``(P,)``.
    """
    from pfnav.experiments.dubins_logged import drives_with_transitions

    t0 = time.perf_counter()
    dyn = make_dynamics(exp_cfg["dynamics"])
    domain = domain_from_config(exp_cfg, dyn)
    basis = basis_from_config(exp_cfg, domain)
    model = experiment_noise(exp_cfg, exp_cfg["data"]["noise"], domain, "data.noise")
    tr = drive_transitions(drives_with_transitions(exp_cfg), domain)
    t_data = time.perf_counter() - t0
    cov = coverage(basis, tr, bandwidth, min_samples=float(exp_cfg["operators"]["min_samples"]))
    t1 = time.perf_counter()
    learned = diffusion_from_transitions(basis, tr, bandwidth, covered=cov.covered)
    t_fit = time.perf_counter() - t1
    true = true_diffusion(basis, model)
    mask = cov.covered & interior_centres(basis, interior_layers)
    err = diffusion_errors(learned, true, mask)
    row = {
        "n_transitions": tr.n_transitions,
        "centres": int(basis.size),
        "compared": err["n_centres"],
        "unknown": err["n_unknown"],
        "median_effective_samples": float(np.median(cov.effective_samples[mask])),
        "median_rel_error": err["median"],
        "median_rel_error_per_coordinate": err["median_per_coordinate"],
        "bias": err["bias"],
        "p90_rel_error": err["p90"],
        "rough_over_smooth": np.nan,
        "true_rough_over_smooth": np.nan,
        "data_seconds": t_data,
        "fit_seconds": t_fit,
    }
    if isinstance(model, TerrainNoise):
        r = model.roughness(basis.centres)
        known = mask & np.all(np.isfinite(learned), axis=1)
        lo, hi = np.quantile(r[known], [0.25, 0.75])
        smooth, rough = known & (r <= lo), known & (r >= hi)
        row["rough_over_smooth"] = float(learned[rough].mean() / learned[smooth].mean())
        row["true_rough_over_smooth"] = float(true[rough].mean() / true[smooth].mean())
    return {**row, "learned": learned, "true": true, "mask": mask}


def accuracy_table(cfg: dict, section: Mapping | None = None) -> pd.DataFrame:
    """One row per (case, log size) of ``section`` (default ``cfg["diffusion_accuracy"]``):
    the columns of :func:`measure_case`, with ``case`` and the case's ``noise`` first."""
    sec = cfg["diffusion_accuracy"] if section is None else section
    exp = sec["experiment"]
    bandwidth = float(sec.get("bandwidth", cfg[exp]["operators"]["bandwidth"]))
    rows = []
    for name, case in sec["cases"].items():
        for n in sec["n_transitions"]:
            exp_cfg = case_config(cfg, exp, case["noise"], int(n), int(sec["seed"]))
            res = measure_case(exp_cfg, bandwidth, int(sec["interior_layers"]))
            for key in ("learned", "true", "mask"):
                res.pop(key)
            rows.append({"case": name, "noise": str(case["noise"]), **res})
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    """The table as the pipe table of docs/benchmarks.md."""
    head = (
        "| case | transitions | compared centres | median eff. samples | median rel. error "
        "(per coordinate) | bias | p90 | D rough / smooth (true) | fit s |\n"
        "|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for _, r in table.iterrows():
        per = ", ".join(f"{100 * v:.1f}" for v in r["median_rel_error_per_coordinate"])
        ratio = (
            "-"
            if np.isnan(r["rough_over_smooth"])
            else f"{r['rough_over_smooth']:.2f} ({r['true_rough_over_smooth']:.2f})"
        )
        lines.append(
            f"| {r['case']} | {r['n_transitions']} | {r['compared']} of {r['centres']} | "
            f"{r['median_effective_samples']:.0f} | {100 * r['median_rel_error']:.1f} % ({per}) | "
            f"{100 * r['bias']:+.1f} % | {100 * r['p90_rel_error']:.1f} % | {ratio} | "
            f"{r['fit_seconds']:.1f} |"
        )
    return head + "\n".join(lines) + "\n"
