"""``pfnav plan`` with its defaults on every scenario of the random suite (issue 20).

The suite (:mod:`pfnav.workflow.random_scenarios`, :mod:`pfnav.experiments.suite`) draws seeded worlds per
vehicle and seed. Here each world is handed to the command line as a user would:

* the map: ``map.npz`` with the ``traversability`` cells of the world's gridded hills (its
  ``grid_shape`` cells, normalised to ``[0, 1]``, in the file layout ``lower``: rows along
  x2) and the ``extent`` of their first and last centres (:func:`write_scenario_map`);
* ``--start``: the start disc's centre; ``--goal``: the target disc's centre;
  ``--goal-radius``: the target's radius; every obstacle disc as ``--obstacle X Y R``;
  ``--vehicle dubins`` for the car's scenarios (:func:`plan_command`);
* nothing else: no ``--rbf``, ``--budget`` or ``--gamma`` (the config's
  ``suite_cli.extra_args``, empty in the committed config, is appended; tests use it for a
  small ``--rbf``).

One job per scenario (:func:`run_scenario`, rule ``suite_cli_scenario``) runs
``python -m pfnav plan`` as a subprocess into ``<dir>/plan/`` and writes
``<dir>/summary.json``: the row of the table (:data:`TABLE_COLUMNS`), the command line, the
tail of its stderr and the CLI's own summary. A run that does not reach (exit 1), fails in
the solver (exit 1, no outputs), refuses its input (exit 2) or dies is a row, not a crash of
the job; the summary is written atomically, last.

Aggregation: :func:`write_table` -> ``figures/table_suite_cli.csv`` (one row per seed set,
vehicle and seed), :func:`write_statistics` -> ``figures/table_suite_cli_statistics.csv``
(per vehicle and seed set: reached %, collisions, median and max cost ratio to fast
marching, median wall seconds, max peak memory).
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from pfnav.errors import InputError
from pfnav.io import atomic_path, read_json, save_npz_atomic, write_json_atomic
from pfnav.workflow.random_scenarios import gridded_hills

#: columns of figures/table_suite_cli.csv, in order
TABLE_COLUMNS = (
    "seed_set",
    "vehicle",
    "seed",
    "exit_code",
    "outcome",
    "reached",
    "collided",
    "int_b_ds",
    "baseline_int_b_ds",
    "ratio",
    "wall_seconds",
    "cli_seconds",
    "peak_mb",
    "cli_peak_rss_mb",
    "child_maxrss_mb",
    "n_rbf",
    "basis_shape",
    "operators",
    "resolution",
)

#: the suite's vehicle name -> ``pfnav plan --vehicle``
CLI_VEHICLES = {"single_integrator": "point", "dubins": "dubins"}

#: lines of the CLI's stderr kept in the job's summary
STDERR_TAIL = 40


def write_scenario_map(cfg: dict, path) -> Path:
    """The world's traversability as an NPZ that ``pfnav plan --terrain`` reads as it is.

    ``cfg`` is a :func:`pfnav.workflow.random_scenarios.random_scenario` config: its ``terrain`` (kind
    ``gridded_hills``) is sampled on its ``grid_shape`` cells over the domain's position
    extent, stored transposed (file layout ``lower``, the CLI's default) with ``extent``.
    """
    if cfg["terrain"].get("kind") != "gridded_hills":
        raise InputError(
            f"suite terrain kind {cfg['terrain'].get('kind')!r}; expected 'gridded_hills'"
        )
    lo, hi = cfg["domain"]["lower"], cfg["domain"]["upper"]
    extent = (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))
    grid = gridded_hills(cfg["terrain"], extent)
    save_npz_atomic(
        path, traversability=np.asarray(grid.values, dtype=float).T, extent=np.array(extent)
    )
    return Path(path)


def plan_command(
    cfg: dict, vehicle: str, map_path, out_dir, extra_args: Sequence[str] = ()
) -> list[str]:
    """The ``pfnav plan`` command line of one scenario (module docstring)."""
    if vehicle not in CLI_VEHICLES:
        raise InputError(f"vehicle {vehicle!r}; expected one of {sorted(CLI_VEHICLES)}")
    start = cfg["sets"]["initial"][0]["centre"]
    target = cfg["sets"]["target"]
    argv = [
        sys.executable,
        "-m",
        "pfnav",
        "plan",
        "--terrain",
        str(map_path),
        "--start",
        *(repr(float(c)) for c in start),
        "--goal",
        *(repr(float(c)) for c in target["centre"]),
        "--goal-radius",
        repr(float(target["radius"])),
    ]
    for ob in cfg["sets"].get("obstacles", []):
        argv += ["--obstacle", *(repr(float(c)) for c in (*ob["centre"], ob["radius"]))]
    if CLI_VEHICLES[vehicle] != "point":
        argv += ["--vehicle", CLI_VEHICLES[vehicle]]
    return [*argv, *(str(a) for a in extra_args), "--out", str(out_dir)]


def run_child(argv: Sequence[str], stdout_path, stderr_path) -> tuple[int, float, float]:
    """Run ``argv`` with its output in files: ``(exit code, wall seconds, maxrss MB)``.

    ``maxrss`` is the child's own maximum resident set size (``os.wait4``: this child and
    the processes it waited for, not this process's other children). It can be below the
    run's true peak: ``pfnav plan``'s stage profiler resets the kernel's high-water mark
    between stages (:mod:`pfnav.profiling`), so it holds the peak since the last reset; the
    CLI's own ``peak_rss_mb`` covers every stage. A negative exit code is the signal that
    killed the child.
    """
    t0 = time.perf_counter()
    with open(stdout_path, "wb") as out, open(stderr_path, "wb") as err:
        proc = subprocess.Popen(list(argv), stdout=out, stderr=err, stdin=subprocess.DEVNULL)
        _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here: Popen must not wait
    seconds = time.perf_counter() - t0
    return proc.returncode, seconds, usage.ru_maxrss / 1024.0  # KB on Linux


def _outcome(code: int, summary: dict | None, stderr: str) -> str:
    if code < 0:
        return f"killed (signal {-code})"
    if "Traceback (most recent call last)" in stderr:
        return "crashed"
    if code == 2:
        return "refused"
    if code == 0:
        return "reached"
    if code == 1:
        return "not_reached" if summary is not None else "solver_failure"
    return f"exit {code}"


def _message(stderr: str) -> str:
    """The CLI's own error line (``pfnav: ...``) or the last line of its stderr."""
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("pfnav:")]
    return (errors or lines or [""])[-1]


def scenario_row(
    summary: dict | None, code: int, wall: float, maxrss_mb: float, stderr: str
) -> dict:
    """The table's columns from the CLI's ``summary.json`` (None: it wrote none).

    ``peak_mb`` is the larger of the CLI's own ``peak_rss_mb`` (every stage, with a
    baseline search in its own process) and the child's ``maxrss`` (:func:`run_child`; the
    only measure when the CLI wrote no summary)."""
    nan = float("nan")
    row = {
        "exit_code": int(code),
        "outcome": _outcome(code, summary, stderr),
        "wall_seconds": float(wall),
        "peak_mb": float(maxrss_mb),
        "child_maxrss_mb": float(maxrss_mb),
        "message": "" if code == 0 else _message(stderr),
    }
    if summary is None:
        return {
            **row,
            "reached": False,
            "collided": None,
            "int_b_ds": nan,
            "baseline_int_b_ds": nan,
            "ratio": nan,
            "cli_seconds": nan,
            "cli_peak_rss_mb": nan,
            "n_rbf": None,
            "basis_shape": "",
            "operators": "",
            "resolution": "",
        }
    base = (summary.get("baseline") or {}).get("traversability")
    cost = summary.get("traversability")
    ratio = cost / base if cost is not None and base else nan
    cli_peak = float(summary.get("peak_rss_mb", nan))
    return {
        **row,
        "peak_mb": max(float(maxrss_mb), cli_peak) if math.isfinite(cli_peak) else row["peak_mb"],
        "reached": bool(summary["reached"]),
        "collided": bool(summary["collided"]),
        "int_b_ds": nan if cost is None else float(cost),
        "baseline_int_b_ds": nan if base is None else float(base),
        "ratio": float(ratio),
        "cli_seconds": float(summary.get("seconds", nan)),
        "cli_peak_rss_mb": cli_peak,
        "n_rbf": summary.get("n_rbf"),
        "basis_shape": " x ".join(str(n) for n in summary.get("basis_shape", [])),
        "operators": summary.get("operators", ""),
        "resolution": summary.get("resolution", ""),
    }


def run_scenario(
    cfg: dict,
    out_summary,
    *,
    vehicle: str,
    seed: int,
    extra_args: Sequence[str] = (),
    log=None,
) -> dict:
    """Write the scenario's map, run ``pfnav plan`` on it, write its row to ``out_summary``.

    Parameters
    ----------
    cfg : dict
        The scenario (:func:`pfnav.workflow.random_scenarios.random_scenario`): its ``domain``,
        ``terrain`` and ``sets`` are read.
    out_summary : path
        ``.../summary.json``; ``map.npz``, ``plan/`` (the CLI's ``--out``) and its
        ``stdout.txt``, ``stderr.txt`` go beside it, replaced on every run.
    extra_args : list of str
        Appended to the command line (the config's ``suite_cli.extra_args``).

    Returns
    -------
    dict
        The summary: the table's columns (but ``seed_set``), ``message``, ``argv``,
        ``stderr_tail`` and ``cli_summary`` (the CLI's summary.json, or None).
    """
    out_summary = Path(out_summary)
    folder = out_summary.parent
    folder.mkdir(parents=True, exist_ok=True)
    plan_dir = folder / "plan"
    shutil.rmtree(plan_dir, ignore_errors=True)  # every run starts from nothing
    map_path = write_scenario_map(cfg, folder / "map.npz")
    argv = plan_command(cfg, vehicle, map_path, plan_dir, extra_args)
    code, wall, peak = run_child(argv, folder / "stdout.txt", folder / "stderr.txt")
    stderr = (folder / "stderr.txt").read_text(errors="replace")
    summary_path = plan_dir / "summary.json"
    cli = read_json(summary_path) if code >= 0 and summary_path.is_file() else None
    row = {"vehicle": vehicle, "seed": int(seed), **scenario_row(cli, code, wall, peak, stderr)}
    record = {
        **row,
        "argv": argv,
        "stderr_tail": stderr.splitlines()[-STDERR_TAIL:],
        "cli_summary": cli,
        "config": {k: cfg[k] for k in ("domain", "terrain", "sets")},
    }
    write_json_atomic(out_summary, record)
    if log is not None:
        log(
            f"suite_cli/{vehicle}/{seed}: exit {code} ({row['outcome']}), ratio "
            f"{row['ratio']:.3f}, {wall:.1f} s, peak {peak:.0f} MB"
        )
    return record


def write_table(summaries: Sequence[tuple[str, object]], out_csv) -> pd.DataFrame:
    """One row per ``(seed set, summary path)`` (:data:`TABLE_COLUMNS`), sorted by seed
    set, vehicle and seed."""
    rows = []
    for seed_set, path in summaries:
        rec = read_json(path)
        missing = [c for c in TABLE_COLUMNS if c != "seed_set" and c not in rec]
        if missing:
            raise InputError(
                f"suite_cli summary {path} lacks {missing}; expected a run_scenario record"
            )
        rows.append({"seed_set": seed_set, **{c: rec[c] for c in TABLE_COLUMNS[1:]}})
    if not rows:
        raise InputError("no suite_cli summaries given; expected at least one")
    table = pd.DataFrame(rows, columns=list(TABLE_COLUMNS)).sort_values(
        ["seed_set", "vehicle", "seed"], ignore_index=True
    )
    with atomic_path(out_csv, ".csv") as tmp:
        table.to_csv(tmp, index=False)
    return table


def _nan_stat(fn, values) -> float:
    v = pd.to_numeric(values, errors="coerce").to_numpy(float)
    v = v[np.isfinite(v)]
    return float(fn(v)) if v.size else math.nan


def statistics(table: pd.DataFrame) -> pd.DataFrame:
    """Per (vehicle, seed set): scenarios, reached %, collided, refused and other failures,
    median and max cost ratio to fast marching (scenarios with both costs), median wall
    seconds, max peak MB."""
    out = []
    for (vehicle, seed_set), g in table.groupby(["vehicle", "seed_set"], sort=True):
        reached = g["reached"].astype(str).str.lower() == "true"
        collided = g["collided"].astype(str).str.lower() == "true"
        out.append(
            {
                "vehicle": vehicle,
                "seed_set": seed_set,
                "scenarios": len(g),
                "reached_pct": 100.0 * float(reached.mean()),
                "collided": int(collided.sum()),
                "refused": int((g["exit_code"] == 2).sum()),
                "failed_other": int((~g["exit_code"].isin([0, 1, 2])).sum()),
                "median_ratio": _nan_stat(np.median, g["ratio"]),
                "max_ratio": _nan_stat(np.max, g["ratio"]),
                "median_wall_seconds": _nan_stat(np.median, g["wall_seconds"]),
                "max_wall_seconds": _nan_stat(np.max, g["wall_seconds"]),
                "max_peak_mb": _nan_stat(np.max, g["peak_mb"]),
            }
        )
    return pd.DataFrame(out)


def write_statistics(table_csv, out_csv) -> pd.DataFrame:
    """:func:`statistics` of a table written by :func:`write_table`, to ``out_csv``."""
    from pfnav.experiments.suite import write_suite_statistics  # the pipeline's imports

    return write_suite_statistics(table_csv, out_csv, statistics)
