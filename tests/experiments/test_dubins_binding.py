"""Example 2 with the binding budget (pfnav.experiments.dubins_binding): the config a case
runs, its scoring into the convergence table, and the committed artefacts' claims."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from pfnav.errors import InputError
from pfnav.experiments import dubins_binding as db
from pfnav.io import write_json_atomic
from pfnav.workflow import names
from pfnav.workflow.config_schema import validate_config
from pfnav.workflow.scenario import load_config, merge


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def test_a_case_runs_the_runs_own_scene_with_the_binding_program(cfg):
    binding = cfg["dubins_planners"]["binding"]
    for run in names.DUBINS_RUNS:
        c = names.dubins_binding_config(cfg, run, [24, 24, 16])
        for key in ("sets", "terrain", "dynamics", "domain", "operators"):
            assert c[key] == cfg[run][key]
        assert c["basis"]["shape"] == [24, 24, 16]
        assert c["data"]["n_samples"] == round(binding["samples_per_rbf"] * 24 * 24 * 16)
        assert c["program"]["gamma"] is None and c["program"]["gamma_over_min"] == 1.01
        assert c["program"]["solver_options"] == {"via": "policy_iteration"}
        assert c["simulation"]["feedback"] == "value"
        # what the binding setting does not name stays the run's
        assert c["program"].get("curvature") == cfg[run]["program"].get("curvature")
        assert c["program"]["obstacle_margin"] == cfg[run]["program"]["obstacle_margin"]
        assert c["simulation"]["n_trajectories"] == cfg[run]["simulation"]["n_trajectories"]
    # a run's own keys are merged after the common ones, and the config is not modified
    per_run = merge(cfg, {"dubins_planners": {"binding": {"runs": {"dubins": {
        "program": {"gamma_over_min": 1.2}}}}}})  # fmt: skip
    assert (
        names.dubins_binding_config(per_run, "dubins", [18, 18, 8])["program"]["gamma_over_min"]
        == 1.2
    )
    assert (
        names.dubins_binding_config(per_run, "dubins_curvature", [18, 18, 8])["program"][
            "gamma_over_min"
        ]
        == 1.01
    )
    assert cfg["dubins"]["basis"]["shape"] == [18, 18, 8]
    with pytest.raises(InputError, match="run 'astar'"):
        names.dubins_binding_config(cfg, "astar", [18, 18, 8])


def test_shape_names_round_trip_and_bad_ones_are_named():
    assert db.shape_name([36, 36, 16]) == "36x36x16"
    assert db.parse_shape("36x36x16") == [36, 36, 16]
    assert names.dubins_binding_case_dir([36, 36, 16]) == "results/dubins_binding/36x36x16"
    for bad in ("36x36", "36xx16", "axbxc", "1x36x16"):
        with pytest.raises(InputError, match=f"basis shape '{bad}'; expected three"):
            db.parse_shape(bad)


def test_bad_binding_settings_are_rejected_naming_the_key(cfg):
    with pytest.raises(InputError, match=r"binding\.table_shape: got \[10, 10, 8\]"):
        validate_config(merge(cfg, {"dubins_planners": {"binding": {"table_shape": [10, 10, 8]}}}))
    with pytest.raises(InputError, match=r"merged into dubins's config: .*program\.gama"):
        validate_config(merge(cfg, {"dubins_planners": {"binding": {"program": {"gama": 1}}}}))


def _planners_table():
    rows = []
    for run, bitstar in (("dubins", 0.5), ("dubins_curvature", 0.8)):
        rows += [
            {"run": run, "planner": "bitstar", "budget": 1.0, "median_int_b_ds": 2 * bitstar},
            {"run": run, "planner": "bitstar", "budget": 5.0, "median_int_b_ds": bitstar},
            {"run": run, "planner": "pfnav", "budget": math.nan, "median_int_b_ds": 3.0},
        ]
    return pd.DataFrame(rows)


def _case(tmp_path, shape, medians):
    name = db.shape_name(shape)
    rec = {
        run: {
            "basis_shape": shape,
            "n_starts": 200,
            "n_reached": 200,
            "n_collided": 0,
            "median_int_b_ds": medians[run],
            "min_gamma": 0.3,
            "gamma": 0.303,
            "seconds": {"snapshots": 1, "operators": 2, "solve": 3, "simulate": 4, "total": 10},
            "peak_rss_mb": 123.0,
        }
        for run in names.DUBINS_RUNS
    }
    path = tmp_path / name / "case.json"
    write_json_atomic(path, rec)
    return name, path


def test_the_convergence_table_divides_by_bitstar_at_its_largest_budget(tmp_path):
    cases = dict(
        [
            _case(tmp_path, [36, 36, 16], {"dubins": 0.55, "dubins_curvature": 0.8}),
            _case(tmp_path, [18, 18, 8], {"dubins": 0.75, "dubins_curvature": 1.2}),
        ]
    )
    t = db.convergence_table(cases, _planners_table())
    assert list(t.columns) == list(db.CONVERGENCE_COLUMNS)
    assert list(t["basis_shape"]) == ["18x18x8", "36x36x16"] * 2  # by run, then centres
    assert list(t["n_centres"]) == [2592, 20736] * 2
    np.testing.assert_allclose(t["over_bitstar"], [1.5, 1.1, 1.5, 1.0])
    fig = db.fig_convergence(t, _planners_table(), 1.15, {"dubins": 2592, "dubins_curvature": 2592})
    assert len(fig.axes) == 2
    # a case.json whose shape is not its name is refused
    wrong = {"24x24x8": cases["18x18x8"]}
    with pytest.raises(InputError, match=r"basis shape \[18, 18, 8\]; expected the case's 24x24x8"):
        db.convergence_table(wrong, _planners_table())
    with pytest.raises(InputError, match="no 'bitstar' row for run 'dubins'"):
        db.convergence_table(cases, _planners_table().query("run != 'dubins'"))


def test_a_refused_run_counts_as_no_start_reached(tmp_path):
    """A run the program refuses by name (a loss budget that binds) is a row of the
    convergence table with nothing reached and an infinite cost, and its message."""
    name, path = _case(tmp_path, [36, 36, 8], {"dubins": 0.55, "dubins_curvature": 0.8})
    rec = json.loads(path.read_text())
    cfg = {"basis": {"shape": [36, 36, 8]}, "simulation": {"n_trajectories": 200}}
    rec["dubins_curvature"] = db.refused_record(cfg, "leak_budget=0.06 binds")
    write_json_atomic(path, rec)
    t = db.convergence_table({name: path}, _planners_table()).set_index("run")
    assert t.loc["dubins_curvature", "n_reached"] == 0
    assert t.loc["dubins_curvature", "over_bitstar"] == math.inf
    assert t.loc["dubins_curvature", "refused"] == "leak_budget=0.06 binds"
    assert t.loc["dubins", "over_bitstar"] == pytest.approx(1.1)
    db.fig_convergence(
        t.reset_index(), _planners_table(), 1.15, {"dubins": 1, "dubins_curvature": 1}
    )
