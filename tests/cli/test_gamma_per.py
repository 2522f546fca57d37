"""``pfnav plan --gamma-per`` / ``--time-weight``: one-line errors, a car's plan per
distance in summary.json, and the default row leaving a plan as it was."""

import json

import pytest

from tests.cli.test_cli import _assert_bad_input, _plan, _run

CAR = ["--vehicle", "dubins", "--start", "1", "5", "-90", "--baseline", "none"]
#: summary.json's keys that are measured, not planned (at any depth)
TIMINGS = {"seconds", "cpu_seconds", "seconds_per_stage", "stages", "peak_rss_mb"}


def _planned(record):
    """``record`` without its :data:`TIMINGS`."""
    if isinstance(record, dict):
        return {k: _planned(v) for k, v in record.items() if k not in TIMINGS}
    return record


@pytest.mark.parametrize(
    "extra, pattern",
    [
        (
            ("--gamma-per", "hours"),
            r"--gamma-per 'hours'; expected one of \['auto', 'time', 'distance'\]",
        ),
        (("--time-weight", "-1"), r"--time-weight '-1'; expected a number >= 0"),
        (("--time-weight", "lots"), r"--time-weight 'lots'; expected a number >= 0"),
        (("--time-weight", "0.2"), r"--time-weight 0.2 with the time row; expected"),
        (("--gamma-per", "distance"), r"--gamma-per distance with --vehicle point; expected"),
        (
            (*CAR, "--gamma-per", "distance", "--noise", "0.1", "--gamma", "4"),
            r"--gamma-per distance with --noise / --collision-probability; expected",
        ),
    ],
)
def test_bad_gamma_row_options_are_one_line_errors(terrain_csv, tmp_path, capsys, extra, pattern):
    out = tmp_path / "out"
    code, _, err = _run(_plan(terrain_csv, out, *extra), capsys)
    _assert_bad_input(code, err, out, pattern)


def test_a_car_plan_per_distance_reports_its_row(terrain_csv, tmp_path, capsys):
    """The forward-only car per distance at --speed 0.5: summary.json names the row and its
    reference speed (--speed, file units per second), the budget binds the predicted row
    (b x seconds, as --gamma), and the path's row is ∫ b ds / 0.5 + 0.1 ∫ b dt."""
    out = tmp_path / "car"
    extra = (*CAR, "--gamma-per", "distance", "--time-weight", "0.1", "--speed", "0.5")
    code, _, err = _run(_plan(terrain_csv, out, *extra, "--yaw-rate", "0.5"), capsys)
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["reached"] and not s["collided"]
    assert s["gamma_row"] == {
        "traversability_per": "distance",
        "reference_speed": 0.5,
        "time_weight": 0.1,
    }
    assert s["gamma"] == pytest.approx(1.01 * s["min_gamma"], rel=1e-9)
    assert s["predicted_traversability"] == pytest.approx(s["gamma"], rel=1e-6)  # it binds
    row = s["traversability"] / 0.5 + 0.1 * s["traversability_dt"]
    assert s["traversability_row"] == pytest.approx(row, rel=1e-12)
    # the closed loop's row near the prediction (measured 0.96 x; the time row's 0.94 x)
    assert s["traversability_row"] == pytest.approx(s["predicted_traversability"], rel=0.1)


def test_the_default_row_leaves_the_plan_as_it_was(terrain_csv, tmp_path, capsys):
    """Without --gamma-per the point's plan is the time row's: the same summary and path as
    with --gamma-per time given."""
    runs = {}
    for name, extra in (("default", ()), ("time", ("--gamma-per", "time"))):
        out = tmp_path / name
        code, _, err = _run(_plan(terrain_csv, out, "--baseline", "none", *extra), capsys)
        assert code == 0, err
        summary = json.loads((out / "summary.json").read_text())
        runs[name] = (_planned(summary), out)
    (default, d_out), (time, t_out) = runs["default"], runs["time"]
    assert default == time
    assert default["gamma_row"] == {"traversability_per": "time"}
    assert default["traversability_row"] == default["traversability_dt"]
    assert (d_out / "path.csv").read_bytes() == (t_out / "path.csv").read_bytes()
