"""The scale experiment (pfnav.experiments.scale) on tiny cases: records, table, figures."""

import numpy as np
import pandas as pd
import pytest

from pfnav.errors import InputError
from pfnav.experiments import scale
from pfnav.scenario import load_config

TINY = {
    "maps": {"astar": "astar"},
    "backends": ["upwind"],
    "start": 0,
    "sides": [13, 17],
    "sides_large": [],
    "samples_per_rbf": 20,
    "seed": 5,
    "bandwidth": 0.5,
    "stencil": "diagonal",
    "program": {
        "gamma": 10.0,
        "gamma_over_fmm": None,
        "boundary_layers": 1,
        "quadrature_per_spacing": 2,
    },
    "n_trajectories": 4,
    "fmm_grid_spacing": 0.05,
}


@pytest.fixture(scope="module")
def experiments():
    return {"astar": load_config(experiment="astar")}


@pytest.fixture(scope="module")
def case_files(experiments, tmp_path_factory):
    d = tmp_path_factory.mktemp("scale")
    paths = []
    for side in TINY["sides"]:
        path = scale.case_path(d, "astar", "upwind", side)
        scale.stage_case(TINY, experiments, "astar", "upwind", side, path)
        paths.append(path)
    return paths


def test_case_record_adds_up(case_files):
    from pfnav.io import read_json

    for path, side in zip(case_files, TINY["sides"], strict=True):
        rec = read_json(path)
        assert rec["n_rbf"] == side * side and rec["n_samples"] == 20 * side * side
        assert set(rec["stages"]) == {*scale.STAGES, "fast_marching"}
        for s in rec["stages"].values():
            assert s["seconds"] > 0 and s["peak_rss_mb"] > 0 and s["peak_mb"] >= 0
        total = sum(rec["stages"][s]["seconds"] for s in scale.STAGES)
        assert rec["seconds_total"] == pytest.approx(total)
        assert rec["peak_rss_mb"] == max(rec["stages"][s]["peak_rss_mb"] for s in scale.STAGES)
        assert rec["status"] == "optimal" and rec["reached"] and rec["fmm_reached"]
        assert 0 < rec["predicted"] <= TINY["program"]["gamma"]
        assert rec["cost_ratio_fmm"] == pytest.approx(rec["int_b_ds"] / rec["fmm_int_b_ds"])
        # fast marching is the continuous optimum: no closed loop beats it by more than
        # the discretisation of the scoring grid
        assert rec["cost_ratio_fmm"] > 0.97
        assert rec["timings"]["solution_solve"] <= rec["stages"]["solve"]["seconds"]


def test_table_and_figures(case_files, tmp_path):
    out = tmp_path / "table_scale.csv"
    table = scale.stage_table(case_files[::-1], out)
    read = pd.read_csv(out)
    assert list(read.columns) == list(scale.COLUMNS)
    assert read["n_rbf"].tolist() == [169, 289]  # sorted by P
    np.testing.assert_allclose(read["seconds_total"], table["seconds_total"], rtol=1e-5)
    for save, name in ((scale.save_fig_scale, "s.png"), (scale.save_fig_convergence, "c.png")):
        save(out, tmp_path / name)
        assert (tmp_path / name).stat().st_size > 10_000


def test_gamma_relative_to_fast_marching_is_active(experiments):
    cfg = {**TINY, "program": {**TINY["program"], "gamma_over_fmm": 1.1}}
    rec = scale.run_case(cfg, experiments, "astar", "upwind", 17)
    assert rec["gamma"] == pytest.approx(1.1 * rec["fmm_int_b_ds"])
    assert rec["predicted"] <= rec["gamma"]
    free = scale.run_case(TINY, experiments, "astar", "upwind", 17)
    assert free["predicted"] > rec["predicted"]  # the budget binds: it lowers E[int b dt]


def test_loglog_slope_of_a_power_law():
    p = np.array([625, 2500, 10_000, 40_000])
    assert scale.loglog_slope(p, 3.0 * p**1.5) == pytest.approx(1.5)
    assert np.isnan(scale.loglog_slope(p[:1], p[:1]))


def test_bad_cases_raise(experiments):
    with pytest.raises(InputError, match="scale map 'mars'"):
        scale.run_case(TINY, experiments, "mars", "upwind", 13)
    with pytest.raises(InputError, match="scale backend 'ansdmd'"):
        scale.run_case(TINY, experiments, "astar", "ansdmd", 13)
    with pytest.raises(InputError, match="scale.start 5"):
        scale.run_case({**TINY, "start": 5}, experiments, "astar", "upwind", 13)
    bad = {**TINY, "program": {**TINY["program"], "gamma_over_fmm": 0.9}}
    with pytest.raises(InputError, match="gamma_over_fmm 0.9"):
        scale.run_case(bad, experiments, "astar", "upwind", 13)
    with pytest.raises(InputError, match="no scale cases"):
        scale.stage_table([], "unused.csv")
