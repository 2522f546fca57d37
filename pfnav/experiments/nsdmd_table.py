"""Table I's files from the timing, scaling and Example 1 records
(:mod:`pfnav.experiments.nsdmd_timing`, :mod:`pfnav.experiments.nsdmd_example1`):
``figures/table1_nsdmd_timing.{csv,md}``, ``figures/table1_nsdmd_example1.csv``, the scaling
notes ``figures/table1_nsdmd_scaling.md`` and ``figures/fig_operator_scaling.png``; and
:func:`run_all`, the records themselves where missing."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pfnav.experiments.nsdmd_example1 import stage_example1
from pfnav.experiments.nsdmd_timing import (
    COLOURS,
    EXPERIMENT,
    LABELS,
    METHODS,
    files,
    slopes,
    stage_scaling,
    stage_table_runs,
)
from pfnav.io import atomic_path, read_json
from pfnav.workflow.plotting import save_figure
from pfnav.workflow.tables import table_lines

TABLE_COLUMNS = [
    "n_rbf",
    "grid",
    "n_samples",
    "ansdmd_seconds",
    "nsdmd_seconds",
    "ansdmd_min_seconds",
    "nsdmd_min_seconds",
    "nsdmd_solver_seconds",
    "nsdmd_cvxpy_seconds",
    "nsdmd_cvxpy_note",
    "paper_nsdmd_matlab_seconds",
    "paper_ansdmd_matlab_seconds",
]
QUALITY = ("min_entry", "markov_residual", "fit_residual", "prediction_error")


def table_frame(record: dict) -> pd.DataFrame:
    rows = []
    for r in record["rows"]:
        row = {k: r[k] for k in TABLE_COLUMNS}
        row["grid"] = "x".join(str(s) for s in r["grid"])
        for method in METHODS:
            for q in QUALITY:
                row[f"{method}_{q}"] = r[method][q]
        rows.append(row)
    return pd.DataFrame(rows)


EXAMPLE_COLUMNS = [
    "method",
    "variant",
    "gamma",
    "status",
    "min_gamma",
    "n_reached",
    "n_trajectories",
    "n_collided",
    "traversability_predicted",
    "traversability_simulated",
    "traversability_relative_error",
]


def example1_frame(record: dict) -> pd.DataFrame:
    rows = []
    for method, e in record["methods"].items():
        for run in e["runs"]:
            row = {k: run.get(k) for k in EXAMPLE_COLUMNS}
            row["method"] = method
            row.update({q: e["quality"][q] for q in QUALITY})
            rows.append(row)
    return pd.DataFrame(rows, columns=EXAMPLE_COLUMNS + list(QUALITY))


def _fmt(v, spec="{:.3g}") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return spec.format(v) if isinstance(v, int | float) else str(v)


#: the columns of the operator-quality tables
QUALITY_HEADER = ("min entry", "Markov residual", "fit residual", "one-step prediction error")


def quality_cells(q: dict) -> list[str]:
    """The cells of :data:`QUALITY_HEADER` from :func:`pfnav.learning.quality.operator_quality`."""
    return [
        f"{q['min_entry']:.3g}",
        f"{q['markov_residual']:.2g}",
        f"{q['fit_residual']:.4g}",
        f"{q['prediction_error']:.4g}",
    ]


def markdown(record: dict, scaling: dict | None, example: dict) -> str:
    m = record["machine"]
    t = table_frame(record)
    lines = [
        "# Table I, reproduced: P-F operator computation time, A-NSDMD against exact NSDMD",
        "",
    ]
    lines += table_lines(
        [
            "# RBF",
            "grid",
            "samples",
            "A-NSDMD (s)",
            "NSDMD fast (s)",
            "NSDMD solver alone, last run (s)",
            "NSDMD cvxpy (s)",
            "paper NSDMD, MATLAB (s)",
            "paper A-NSDMD, MATLAB (s)",
            "fastest run A-NSDMD / NSDMD (s)",
        ],
        (
            [
                r.n_rbf,
                r.grid,
                r.n_samples,
                _fmt(r.ansdmd_seconds),
                _fmt(r.nsdmd_seconds),
                _fmt(r.nsdmd_solver_seconds),
                _fmt(r.nsdmd_cvxpy_seconds) if r.nsdmd_cvxpy_seconds is not None else "—",
                _fmt(r.paper_nsdmd_matlab_seconds),
                _fmt(r.paper_ansdmd_matlab_seconds),
                f"{_fmt(r.ansdmd_min_seconds)} / {_fmt(r.nsdmd_min_seconds)}",
            ]
            for r in t.itertuples(index=False)
        ),
    )
    notes = sorted({r.nsdmd_cvxpy_note for r in t.itertuples() if r.nsdmd_cvxpy_note})
    lines += [
        "",
        "## Operator quality (all m + 1 = 3 flows)",
        "",
    ]
    lines += table_lines(
        ["# RBF", "method", *QUALITY_HEADER],
        ([r["n_rbf"], LABELS[m], *quality_cells(r[m])] for r in record["rows"] for m in METHODS),
    )
    lines += [
        "",
        f"## What the choice does to Example 1 (configured gamma = {example['gamma']})",
        "",
    ]

    def run_cells(method: str, r: dict) -> list:
        reached = f"{r['n_reached']}/{r['n_trajectories']}" if "n_reached" in r else "—"
        low = r.get("min_gamma", "")
        if "min_gamma" in r and low is None:
            low = "none (infeasible for every gamma)"
        return [
            LABELS[method],
            r["variant"],
            "none" if r["gamma"] is None else r["gamma"],
            r["status"],
            _fmt(low, "{:.3f}"),
            reached,
            _fmt(r.get("n_collided"), "{}"),
            _fmt(r.get("traversability_predicted"), "{:.4f}"),
            _fmt(r.get("traversability_simulated"), "{:.4f}"),
            _fmt(r.get("traversability_relative_error"), "{:.3f}"),
        ]

    lines += table_lines(
        [
            "method",
            "h0 coefficients",
            "gamma",
            "solver status",
            "smallest feasible gamma",
            "reached",
            "collided",
            "predicted d2 v",
            "simulated ∫ b dt",
            "rel. error",
        ],
        (run_cells(m, r) for m, e in example["methods"].items() for r in e["runs"]),
    )
    lines.append("")
    lines += table_lines(
        ["method", *QUALITY_HEADER],
        ([LABELS[m], *quality_cells(e["quality"])] for m, e in example["methods"].items()),
    )
    lines += ["", "## Protocol and notes", ""]
    lines += [
        f"- Seconds: median of {record['repeats']} runs in one process (A-NSDMD and NSDMD "
        "runs alternating), on the same snapshot data, to build the P-F matrices of all three flows (u = 0, e1, e2) of the single "
        "integrator on [-3, 3]^2, including basis evaluation, Gram matrices and the "
        "generators (`TransferOperatorEstimator.fit`). NSDMD fast = A-NSDMD's pipeline (its "
        "matrix is the warm start) plus `pfnav.learning.nsdmd.nsdmd`; 'solver alone' is "
        "`pfnav.learning.nsdmd.nsdmd` in the last run (not a median). The cvxpy reference ran once, in a child process.",
        f"- Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy "
        f"{m['numpy']} ({m['blas']}, BLAS threads {m['blas_threads']}). One-minute load "
        f"average {record['load_before']:.2f} before and {record['load_after']:.2f} after "
        "(a load above the core count means other processes shared the machine and the "
        "times are inflated).",
        "- The paper's figures are MATLAB on an i7-10700K (8 cores), basis and sample count "
        "not stated.",
        "- Fit residual: sqrt(sum_j ||G K_j - A_j||_F^2 / sum_j ||A_j||_F^2) on the training "
        "data. One-step prediction error: sqrt(sum_j ||Psi(X) K_j - Psi(Y_j)||_F^2 / sum_j "
        "||Psi(X) - Psi(Y_j)||_F^2) on held-out samples (1 = no better than K = I).",
        "- Fast NSDMD: every matrix certified optimal (Frank-Wolfe gap <= 1e-8 of the "
        "squared objective).",
    ]
    lines += [f"- NSDMD cvxpy: {n}." for n in notes]
    if scaling is not None:
        lines += scaling_notes(record, scaling)
    lines.append(
        "- Example 1: the `single_integrator` experiment with only `operators.method` "
        "changed ('as configured'); 'consistent h0' uses the same operators with h0's "
        "coefficients fitted nonnegative and set to zero on the blocked obstacle centres "
        "(the projection of the indicator h0 rings into the obstacle, and NSDMD's local, "
        "positive generators cannot carry that mass out). Quality figures of Example 1's "
        "operators on 20000 held-out samples."
    )
    return "\n".join(lines) + "\n"


def scaling_notes(record: dict, scaling: dict) -> list[str]:
    """The notes of Table I that the scaling sweep gives (agreement with cvxpy, the cvxpy
    power law at the table's sizes, the fitted slopes): the last notes of
    :func:`markdown` with a sweep, and the body of :func:`stage_scaling_notes`."""
    lines = []
    agree = [e for e in scaling["series"]["nsdmd_cvxpy"] if e.get("objective_rel_diff") is not None]
    if agree:
        lines.append(
            "- Fast against cvxpy on the same data: largest relative objective difference "
            + ", ".join(f"{e['objective_rel_diff']:.1e} at {e['n_rbf']}" for e in agree)
            + " RBFs; cvxpy seconds "
            + ", ".join(f"{e['seconds']:.3g} at {e['n_rbf']}" for e in agree)
            + " (see fig_operator_scaling.png)."
        )
    pts = [e for e in scaling["series"]["nsdmd_cvxpy"] if e["seconds"]]
    if len(pts) >= 2:
        coef = np.polyfit(np.log([e["n_rbf"] for e in pts]), np.log([e["seconds"] for e in pts]), 1)
        lines.append(
            f"- A power law fitted to the cvxpy series ({pts[0]['n_rbf']}-{pts[-1]['n_rbf']} "
            "RBFs) predicts "
            + ", ".join(
                f"{math.exp(np.polyval(coef, math.log(r['n_rbf']))):.3g} s at {r['n_rbf']}"
                for r in record["rows"]
            )
            + " RBFs (an extrapolation, not a measurement)."
        )
    sl = slopes(scaling)
    lines.append(
        "- Log-log slopes of seconds against RBFs, fitted to the three largest sizes: "
        + ", ".join(f"{LABELS[k]} {v:.2f}" for k, v in sl.items() if v is not None)
        + "."
    )
    return lines


def stage_table(table_json, scaling_json, example_json, out_csv, out_md, out_example_csv):
    record = read_json(table_json)
    scaling = read_json(scaling_json) if scaling_json else None
    example = read_json(example_json)
    frame = table_frame(record)
    with atomic_path(out_csv, ".csv") as tmp:
        frame.to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(out_example_csv, ".csv") as tmp:
        example1_frame(example).to_csv(tmp, index=False, float_format="%.6g")
    with atomic_path(out_md, ".md") as tmp:
        tmp.write_text(markdown(record, scaling, example))
    return frame


def stage_scaling_notes(table_json, scaling_json, out_md) -> str:
    """``figures/table1_nsdmd_scaling.md``: :func:`scaling_notes` of the sweep, the notes
    that :func:`stage_table` leaves out when it is given no sweep."""
    text = (
        "\n".join(
            ["# Table I's scaling sweep (`snakemake --cores 2 table1_scaling`)", ""]
            + scaling_notes(read_json(table_json), read_json(scaling_json))
        )
        + "\n"
    )
    with atomic_path(out_md, ".md") as tmp:
        tmp.write_text(text)
    return text


# -- figure -----------------------------------------------------------------------------------


def fig_operator_scaling(scaling: dict, table: dict | None = None):
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for key in ("ansdmd", "nsdmd", "nsdmd_cvxpy"):
        pts = [(e["n_rbf"], e["seconds"]) for e in scaling["series"][key] if e["seconds"]]
        if not pts:
            continue
        x, y = np.array(pts, dtype=float).T
        slope = slopes(scaling).get(key)
        label = LABELS[key] + (f" (slope {slope:.2f})" if slope is not None else "")
        ax.loglog(x, y, "o-", color=COLOURS[key], label=label)
    if table is not None:
        n = [r["n_rbf"] for r in table["rows"]]
        for key, name in (("ansdmd", "A-NSDMD"), ("nsdmd", "NSDMD")):
            ax.loglog(
                n,
                [r[f"paper_{key}_matlab_seconds"] for r in table["rows"]],
                "s--",
                mfc="none",
                color=COLOURS[key],
                label=f"{name}, paper (MATLAB)",
            )
    ax.set_xlabel("number of RBFs P")
    ax.set_ylabel("seconds (3 P-F matrices, basis evaluation included)")
    ax.set_title(
        f"Operator fits on {scaling['machine']['cores']} cores (median of {scaling['repeats']})"
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def save_fig_scaling(scaling_json, table_json, out) -> None:
    table = read_json(table_json) if table_json else None
    save_figure(fig_operator_scaling(read_json(scaling_json), table), out)


# -- every record of the table (the notebooks' artefacts) -------------------------------------


def run_all(cfg: dict, example_cfg: dict, results_dir, name: str = EXPERIMENT) -> dict:
    """The three records Table I is made from, running every stage whose record is missing
    (reuses workflow artefacts); returns ``{"table_runs", "scaling", "example1"}`` records."""
    f = files(results_dir)
    if not f["table_runs"].exists():
        stage_table_runs(cfg, f["table_runs"], name)
    if not f["scaling"].exists():
        stage_scaling(cfg, f["scaling"], name)
    if not f["example1"].exists():
        stage_example1(cfg, example_cfg, results_dir, f["example1"], name)
    return {k: read_json(v) for k, v in f.items()}
