"""``pfnav plan`` on suite scenarios (pfnav.experiments.suite_cli): one tiny scenario run
through the job function with a small resolution passed as extra arguments (the config's
``suite_cli.extra_args`` hook), one refused run, the table and its statistics."""

import json

import numpy as np
import pandas as pd
import pytest

from pfnav.errors import InputError
from pfnav.experiments.suite_cli import (
    TABLE_COLUMNS,
    plan_command,
    run_scenario,
    write_scenario_map,
    write_statistics,
    write_table,
)
from pfnav.maps import read_map
from pfnav.workflow.config_schema import validate_config
from pfnav.workflow.random_scenarios import gridded_hills, random_scenario
from pfnav.workflow.scenario import load_config, merge

#: small enough for seconds: 21 centres a side (the fewest a 1 m goal disc allows)
SMALL_ARGS = ["--rbf", "21", "--samples-per-rbf", "20"]


@pytest.fixture(scope="module")
def suite_settings():
    return load_config(experiment="suite")


@pytest.fixture(scope="module")
def tiny_run(suite_settings, tmp_path_factory):
    cfg = random_scenario("single_integrator", 0, suite_settings)
    out = tmp_path_factory.mktemp("suite_cli") / "single_integrator/0/summary.json"
    rec = run_scenario(cfg, out, vehicle="single_integrator", seed=0, extra_args=SMALL_ARGS)
    return cfg, out, rec


def test_the_map_file_is_the_scenarios_world(suite_settings, tmp_path):
    cfg = random_scenario("single_integrator", 3, suite_settings)
    path = write_scenario_map(cfg, tmp_path / "map.npz")
    grid = read_map(path)  # as `pfnav plan --terrain map.npz` reads it, no other option
    expected = gridded_hills(cfg["terrain"], (0.0, 10.0, 0.0, 10.0))
    assert grid.kind == "traversability" and grid.extent == (0.0, 10.0, 0.0, 10.0)
    assert grid.shape == (60, 60) and grid.obstacle_mask is None
    np.testing.assert_array_equal(grid.values, expected.values)
    # the command line: start and target centres, the target radius, every obstacle disc
    argv = plan_command(cfg, "dubins", path, tmp_path / "plan")
    text = " ".join(argv)
    start, target = cfg["sets"]["initial"][0], cfg["sets"]["target"]
    assert f"--start {start['centre'][0]!r} {start['centre'][1]!r}" in text
    assert f"--goal {target['centre'][0]!r} {target['centre'][1]!r}" in text
    assert f"--goal-radius {target['radius']!r}" in text
    assert argv.count("--obstacle") == len(cfg["sets"]["obstacles"])
    assert "--vehicle dubins" in text
    for flag in ("--rbf", "--budget", "--gamma"):  # the CLI's defaults
        assert flag not in argv
    assert "--vehicle" not in plan_command(cfg, "single_integrator", path, tmp_path / "p")


def test_the_row_is_the_clis_summary(tiny_run):
    cfg, out, rec = tiny_run
    assert json.loads(out.read_text()) == json.loads(json.dumps(rec))
    cli = json.loads((out.parent / "plan" / "summary.json").read_text())
    assert rec["cli_summary"] == cli
    assert rec["exit_code"] == (0 if cli["reached"] else 1)
    assert rec["outcome"] == ("reached" if cli["reached"] else "not_reached")
    assert rec["reached"] == cli["reached"] and rec["collided"] == cli["collided"]
    assert rec["int_b_ds"] == cli["traversability"]
    assert rec["baseline_int_b_ds"] == cli["baseline"]["traversability"]
    assert cli["baseline"]["name"] == "fast_marching"
    assert rec["ratio"] == pytest.approx(cli["traversability"] / cli["baseline"]["traversability"])
    assert rec["n_rbf"] == cli["n_rbf"] == 21 * 21
    assert rec["basis_shape"] == "21 x 21" and rec["resolution"] == cli["resolution"]
    assert rec["operators"] == cli["operators"]
    assert rec["cli_seconds"] == cli["seconds"] < rec["wall_seconds"]
    assert rec["cli_peak_rss_mb"] == cli["peak_rss_mb"]
    assert rec["peak_mb"] == max(rec["cli_peak_rss_mb"], rec["child_maxrss_mb"]) > 50
    # the command line the job ran: the scenario's own and the extra arguments
    assert rec["argv"][-2 - len(SMALL_ARGS) : -2] == SMALL_ARGS
    assert cli["start"] == cfg["sets"]["initial"][0]["centre"]
    assert cli["goal"] == cfg["sets"]["target"]["centre"]
    assert cli["goal_radius"] == cfg["sets"]["target"]["radius"]
    assert cli["obstacles"] == [[*o["centre"], o["radius"]] for o in cfg["sets"]["obstacles"]]
    assert cli["vehicle"] == "point"


def test_a_refused_run_is_a_row_and_a_rerun_starts_from_nothing(suite_settings, tmp_path):
    cfg = random_scenario("dubins", 1, suite_settings)
    out = tmp_path / "dubins/1/summary.json"
    (out.parent / "plan").mkdir(parents=True)
    (out.parent / "plan" / "stale.txt").write_text("an earlier run's leftover")
    rec = run_scenario(cfg, out, vehicle="dubins", seed=1, extra_args=["--rbf", "3"])
    assert rec["exit_code"] == 2 and rec["outcome"] == "refused"
    assert "--rbf '3'; expected an integer >= 4" in rec["message"]
    assert rec["reached"] is False and rec["cli_summary"] is None
    assert np.isnan(rec["ratio"]) and np.isnan(rec["int_b_ds"])
    assert rec["peak_mb"] == rec["child_maxrss_mb"] > 0
    assert not (out.parent / "plan").exists()  # the CLI writes nothing on bad input
    assert json.loads(out.read_text())["exit_code"] == 2
    assert (
        "--vehicle" in rec["argv"] and rec["argv"][rec["argv"].index("--vehicle") + 1] == "dubins"
    )


def test_table_and_statistics(tiny_run, suite_settings, tmp_path):
    _, out, rec = tiny_run
    refused = run_scenario(
        random_scenario("dubins", 1, suite_settings),
        tmp_path / "dubins/1/summary.json",
        vehicle="dubins",
        seed=1,
        extra_args=["--rbf", "3"],
    )
    assert refused["exit_code"] == 2
    table = write_table(
        [("suite", out), ("suite_heldout", tmp_path / "dubins/1/summary.json")],
        tmp_path / "table.csv",
    )
    assert list(table.columns) == list(TABLE_COLUMNS)
    read = pd.read_csv(tmp_path / "table.csv")
    assert len(read) == 2 and set(read["seed_set"]) == {"suite", "suite_heldout"}
    row = read[read["vehicle"] == "single_integrator"].iloc[0]
    assert row["ratio"] == pytest.approx(rec["ratio"])
    assert row["wall_seconds"] == pytest.approx(rec["wall_seconds"])
    stats = write_statistics(tmp_path / "table.csv", tmp_path / "stats.csv")
    by = {(r.vehicle, r.seed_set): r for r in stats.itertuples()}
    si = by[("single_integrator", "suite")]
    assert si.scenarios == 1 and si.reached_pct == (100.0 if rec["reached"] else 0.0)
    assert si.median_ratio == pytest.approx(rec["ratio"]) == si.max_ratio
    assert si.max_peak_mb == pytest.approx(rec["peak_mb"])
    car = by[("dubins", "suite_heldout")]
    assert car.reached_pct == 0.0 and car.refused == 1 and np.isnan(car.median_ratio)
    assert pd.read_csv(tmp_path / "stats.csv").shape == stats.shape


def test_table_rejects_a_foreign_summary(tmp_path):
    (tmp_path / "s.json").write_text(json.dumps({"vehicle": "dubins"}))
    with pytest.raises(InputError, match="lacks"):
        write_table([("suite", tmp_path / "s.json")], tmp_path / "t.csv")


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"seed_sets": ["suite", "nope"]}, r"suite_cli.seed_sets\[1\]: got 'nope'"),
        ({"vehicles": ["car"]}, r"suite_cli.vehicles\[0\]: got 'car'; expected one of"),
        ({"extra_args": "--rbf 12"}, "suite_cli.extra_args: got '--rbf 12'"),
        ({"seed": 1}, "suite_cli.seed: unknown key"),
    ],
)
def test_config_section_is_checked(override, message):
    cfg = load_config()
    assert validate_config(cfg) is cfg
    with pytest.raises(InputError, match=message):
        validate_config(merge(cfg, {"suite_cli": override}))
