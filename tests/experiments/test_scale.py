"""The scale experiment (pfnav.experiments.scale) on tiny cases: records, table, figures."""

import numpy as np
import pandas as pd
import pytest

from pfnav.errors import InputError
from pfnav.experiments import scale, scale_tables
from pfnav.workflow.scenario import load_config

TINY = {
    "maps": {
        "astar": {
            "section": "astar",
            "start": 0,
            "quadrature_per_spacing": 2,
            "fmm_grid_spacing": 0.05,
            "simulation": {"dt": 0.01, "t_max": 40.0, "seed": 3, "feedback": "ratio"},
        },
        "jacksboro": {
            "section": "terrains",
            "scenario": "dem",
            "start_radius": 1.5,
            "data_dt": 0.01,
            "quadrature_per_spacing": 2,
            "fmm_grid_spacing": 0.25,
            "simulation": {"dt": 0.1, "t_max": 200.0},
        },
    },
    "backends": ["upwind"],
    "sides": [13, 17],
    "sides_large": [],
    "samples_per_rbf": 20,
    "seed": 5,
    "bandwidth": 0.5,
    "stencil": "diagonal",
    "program": {
        "gamma": 10.0,
        "gamma_over_min": None,
        "gamma_over_fmm": None,
        "control_bound": [1.0, 1.0],
        "speed_bound": None,
        "boundary_layers": 1,
    },
    "fmm": {"b_floor": 1.0e-3, "order": 2},
    "soundness": {"cells": 121, "grid_error_spacings": 1.5, "h0_samples": 500},
    "n_trajectories": 4,
}


@pytest.fixture(scope="module")
def experiments():
    full = load_config()
    return {"astar": full["astar"], "terrains": full["terrains"]}


@pytest.fixture(scope="module")
def case_files(experiments, tmp_path_factory):
    d = tmp_path_factory.mktemp("scale")
    paths = []
    for side in TINY["sides"]:
        path = scale.case_path(d, "astar", "upwind", side)
        scale.stage_case(TINY, experiments, "astar", "upwind", side, path)
        paths.append(path)
    return paths


@pytest.mark.slow
def test_case_record_adds_up(case_files):
    from pfnav.io import read_json

    for path, side in zip(case_files, TINY["sides"], strict=True):
        rec = read_json(path)
        assert rec["n_rbf"] == side * side and rec["n_samples"] == 20 * side * side
        # gamma from the config: no min_gamma stage
        assert set(rec["stages"]) == {*scale.STAGES, "fast_marching"} - {"min_gamma"}
        for s in rec["stages"].values():
            assert s["seconds"] > 0 and s["peak_rss_mb"] > 0 and s["peak_mb"] >= 0
        stages = [s for s in scale.STAGES if s in rec["stages"]]
        total = sum(rec["stages"][s]["seconds"] for s in stages)
        assert rec["seconds_total"] == pytest.approx(total)
        assert rec["peak_rss_mb"] == max(rec["stages"][s]["peak_rss_mb"] for s in stages)
        assert rec["status"] == "optimal" and rec["reached"] and rec["fmm_reached"]
        assert 0 < rec["predicted"] <= TINY["program"]["gamma"]
        assert rec["cost_ratio_fmm"] == pytest.approx(rec["int_b_ds"] / rec["fmm_int_b_ds"])
        # fast marching is the continuous optimum: no closed loop beats it by more than
        # the discretisation of the scoring grid
        assert rec["cost_ratio_fmm"] > 0.97
        assert rec["timings"]["solution_solve"] <= rec["stages"]["solve"]["seconds"]
        # physics: no closed loop of speed <= v_max beats the soundness bound
        assert rec["v_max"] == pytest.approx(np.sqrt(2))  # the box alone
        assert rec["relaxation_ratio"] == pytest.approx(rec["predicted"] / rec["lower_bound"])
        assert rec["simulated"] >= rec["lower_bound"]
        assert rec["fmm_coarse_ratio"] > 0.97


@pytest.mark.slow
def test_table_and_figures(case_files, tmp_path):
    out = tmp_path / "table_scale.csv"
    table = scale_tables.stage_table(case_files[::-1], out)
    read = pd.read_csv(out)
    assert list(read.columns) == list(scale.COLUMNS)
    assert read["n_rbf"].tolist() == [169, 289]  # sorted by P
    assert read["seconds_min_gamma"].isna().all()  # no gamma rule: no smallest-gamma LP
    np.testing.assert_allclose(read["seconds_total"], table["seconds_total"], rtol=1e-5)
    for save, name in (
        (scale_tables.save_fig_scale, "s.png"),
        (scale_tables.save_fig_convergence, "c.png"),
    ):
        save(out, tmp_path / name)
        assert (tmp_path / name).stat().st_size > 10_000


def tight(**program):
    return {**TINY, "program": {**TINY["program"], **program}}


@pytest.mark.slow
def test_tight_gamma_and_speed_bound_on_the_jacksboro_dem(experiments):
    cfg = tight(gamma_over_min=1.05, speed_bound=1.0)
    rec = scale.run_case(cfg, experiments, "jacksboro", "upwind", 13)
    assert rec["gamma_rule"] == "gamma_over_min" and rec["min_gamma"] > 0
    assert rec["gamma"] == pytest.approx(1.05 * rec["min_gamma"])
    assert rec["min_gamma"] <= rec["predicted"] <= rec["gamma"]
    assert rec["v_max"] == 1.0 and rec["speed_bound"] == 1.0
    # the program's own smallest E[int b dt] is above what physics allows at speed 1
    assert rec["min_gamma"] >= 0.99 * rec["lower_bound"]
    assert rec["reached"] and rec["reached_h0"] == rec["n_h0"]
    assert rec["cost_ratio_fmm"] > 0.97
    assert {"min_gamma", "solve"} <= set(rec["stages"])
    # the case's map is the terrains DEM (km): its extent and start
    assert rec["start"] == experiments["terrains"]["dem"]["start"]
    assert rec["fmm_int_b_ds"] > 1.0
    # the diagnostic of the excess: the chain's optimum = resolution of b x the chain itself
    assert rec["program_ratio"] == pytest.approx(rec["chain_ratio"] * rec["b_resolution_ratio"])
    assert rec["program_ratio"] == pytest.approx(rec["min_gamma"] / rec["optimum_h0"])
    assert rec["program_ratio"] > 0.97  # no chain beats the optimum


def test_map_sources_are_narrow():
    full = load_config()
    src = scale.map_sources(TINY, full, "jacksboro")
    assert src == {"terrains": {"dem": full["terrains"]["dem"]}}
    assert scale.map_sources(TINY, full, "astar") == {"astar": full["astar"]}


@pytest.mark.slow
def test_gamma_relative_to_fast_marching_is_active(experiments):
    rec = scale.run_case(tight(gamma_over_fmm=1.1), experiments, "astar", "upwind", 17)
    assert rec["gamma"] == pytest.approx(1.1 * rec["fmm_int_b_ds"])
    assert rec["predicted"] <= rec["gamma"]
    free = scale.run_case(TINY, experiments, "astar", "upwind", 17)
    assert free["predicted"] > rec["predicted"]  # the budget binds: it lowers E[int b dt]


def test_loglog_slope_of_a_power_law():
    p = np.array([625, 2500, 10_000, 40_000])
    assert scale_tables.loglog_slope(p, 3.0 * p**1.5) == pytest.approx(1.5)
    assert np.isnan(scale_tables.loglog_slope(p[:1], p[:1]))


def test_bad_cases_raise(experiments):
    with pytest.raises(InputError, match="scale map 'mars'"):
        scale.run_case(TINY, experiments, "mars", "upwind", 13)
    with pytest.raises(InputError, match="scale backend 'ansdmd'"):
        scale.run_case(TINY, experiments, "astar", "ansdmd", 13)
    bad_start = {**TINY, "maps": {**TINY["maps"], "astar": {**TINY["maps"]["astar"], "start": 5}}}
    with pytest.raises(InputError, match="scale.maps.astar.start 5"):
        scale.run_case(bad_start, experiments, "astar", "upwind", 13)
    with pytest.raises(InputError, match="gamma_over_fmm 0.9"):
        scale.run_case(tight(gamma_over_fmm=0.9), experiments, "astar", "upwind", 13)
    with pytest.raises(InputError, match="expected at most one of"):
        scale.run_case(
            tight(gamma_over_fmm=1.1, gamma_over_min=1.1), experiments, "astar", "upwind", 13
        )
    only_astar = {**TINY, "maps": {"astar": TINY["maps"]["astar"]}}
    with pytest.raises(InputError, match="'jacksboro' is not in scale.maps"):
        scale.run_case(only_astar, experiments, "jacksboro", "upwind", 13)
    with pytest.raises(InputError, match="no scale cases"):
        scale_tables.stage_table([], "unused.csv")


def test_scale_schema_names_bad_program_values():
    from pfnav.workflow.config_schema import config_errors

    full = load_config()
    bad = {**full, "scale": {**full["scale"], "program": {**full["scale"]["program"]}}}
    bad["scale"]["program"]["speed_bound"] = 0.0
    bad["scale"]["program"]["gamma_over_min"] = 0.5
    errors = "\n".join(config_errors(bad))
    assert "scale.program.speed_bound: got 0.0" in errors
    assert "scale.program.gamma_over_min: got 0.5" in errors
    assert config_errors(full) == []
