"""End-to-end test of one small suite scenario and the suite's aggregation."""

import shutil

import numpy as np
import pandas as pd
import pytest

from pfnav.errors import InputError
from pfnav.experiments.suite import (
    TABLE_COLUMNS,
    run_scenario,
    save_fig_suite,
    write_suite_statistics,
    write_table_suite,
)
from pfnav.io import read_json, write_json_atomic
from pfnav.program.soundness import geodesic_distance
from pfnav.workflow.pipeline import load_results
from pfnav.workflow.random_scenarios import random_scenario
from pfnav.workflow.scenario import Scenario, load_config, merge

#: a coarse single integrator (15 x 15 centres, d = 0.71 m) so that a scenario takes seconds
SMALL = {
    "vehicles": {
        "single_integrator": {
            "basis": {"shape": [15, 15]},
            "data": {"samples_per_rbf": 40},
            "simulation": {"n_trajectories": 8},
        }
    },
    "soundness": {"cells": 121, "h0_samples": 1000},
}


@pytest.fixture(scope="module")
def small_suite(tmp_path_factory):
    settings = merge(load_config(experiment="suite"), SMALL)
    out = tmp_path_factory.mktemp("suite")
    rows = {}
    for seed in (0, 1):
        cfg = random_scenario("single_integrator", seed, settings, "upwind")
        path = out / f"single_integrator/upwind/{seed}/summary.json"
        rows[seed] = run_scenario(
            cfg,
            settings["soundness"],
            path,
            vehicle="single_integrator",
            backend="upwind",
            seed=seed,
        )
    return settings, out, rows


@pytest.mark.slow
def test_scenario_summary_is_consistent_and_the_bound_holds_per_trajectory(small_suite):
    settings, out, rows = small_suite
    for seed in rows:
        rec = read_json(out / f"single_integrator/upwind/{seed}/summary.json")
        assert rec["config"] == random_scenario("single_integrator", seed, settings, "upwind")
        assert rec["predicted"] == rec["pipeline"]["traversability_predicted"]
        assert rec["relaxation_ratio"] == pytest.approx(rec["predicted"] / rec["lower_bound"])
        assert rec["sound"] == (rec["relaxation_ratio"] >= 0.9)
        assert rec["n_reached"] + rec["n_left"] <= rec["n_trajectories"] == 8
        # the physical bound: no closed-loop trajectory accumulates less than T(x0) / v_max
        res = load_results(out / f"single_integrator/upwind/{seed}/run")
        sc = Scenario.from_config(rec["config"])
        field = geodesic_distance(sc.traversability, sc.extent, sc.target, sc.obstacles, 121)
        x0 = res["trajectories"]["states"][:, 0]
        reached = res["metrics"]["reached"].to_numpy()
        floor = field.lower_at(x0) / rec["v_max"]
        assert np.all(res["metrics"]["int_b_dt"].to_numpy()[reached] >= floor[reached])
        # and the median cost ratio is that of the reached trajectories
        ratio = res["metrics"]["int_b_ds"].to_numpy()[reached] / field.estimate_at(x0)[reached]
        assert rec["cost_ratio_fmm"] == pytest.approx(np.median(ratio), rel=0.02)
        assert rec["cost_ratio_fmm"] >= 0.98  # no closed loop beats the optimum


@pytest.mark.slow
def test_rerun_replaces_the_old_run(small_suite):
    settings, out, rows = small_suite
    stale = out / "rerun"
    shutil.copytree(out / "single_integrator/upwind/0", stale)  # artefacts of 8 trajectories
    cfg = random_scenario("single_integrator", 0, settings, "upwind")
    cfg["simulation"]["n_trajectories"] = 4  # a changed config must not reuse them
    row = run_scenario(
        cfg,
        settings["soundness"],
        stale / "summary.json",
        vehicle="single_integrator",
        backend="upwind",
        seed=0,
    )
    assert row["n_trajectories"] == 4
    assert len(load_results(stale / "run")["metrics"]) == 4


@pytest.mark.slow
def test_table_and_figure(small_suite, tmp_path):
    _, out, rows = small_suite
    paths = [out / f"single_integrator/upwind/{s}/summary.json" for s in (1, 0)]
    table = write_table_suite(paths, tmp_path / "table_suite.csv")
    assert list(table.columns) == list(TABLE_COLUMNS)
    assert table["seed"].tolist() == [0, 1]
    again = pd.read_csv(tmp_path / "table_suite.csv")
    assert again["n_reached"].tolist() == [rows[0]["n_reached"], rows[1]["n_reached"]]
    stats = write_suite_statistics(tmp_path / "table_suite.csv", tmp_path / "stats.csv")
    assert pd.read_csv(tmp_path / "stats.csv")["scenarios"].tolist() == [2]
    assert stats.loc[0, "scenarios"] == 2
    total = rows[0]["n_trajectories"] + rows[1]["n_trajectories"]
    assert stats.loc[0, "reached_pct"] == pytest.approx(
        100 * (rows[0]["n_reached"] + rows[1]["n_reached"]) / total
    )
    save_fig_suite(tmp_path / "table_suite.csv", tmp_path / "fig_suite.png")
    assert (tmp_path / "fig_suite.png").stat().st_size > 10_000


def test_table_rejects_a_foreign_summary(tmp_path):
    write_json_atomic(tmp_path / "summary.json", {"n_reached": 3})
    with pytest.raises(InputError, match="lacks"):
        write_table_suite([tmp_path / "summary.json"], tmp_path / "t.csv")
    assert not (tmp_path / "t.csv").exists()
    with pytest.raises(InputError, match="no suite summaries"):
        write_table_suite([], tmp_path / "t.csv")
