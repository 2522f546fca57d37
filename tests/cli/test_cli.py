"""The ``pfnav`` command line, in-process (``pfnav.cli.main``) and once as a subprocess."""

import csv
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from pfnav.cli import build_parser, main
from tests.map_files import diagonal_hill

EXTENT = ["0", "6", "0", "6"]
FAST = ["--rbf", "10", "--samples-per-rbf", "40"]


def _run(argv, capsys):
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _plan(terrain, out, *extra):
    return [
        "plan",
        "--terrain",
        terrain,
        "--extent",
        *EXTENT,
        "--start",
        "1",
        "5",
        "--goal",
        "5",
        "1",
        "--goal-radius",
        "1.2",
        *FAST,
        "--out",
        out,
        *extra,
    ]


def _assert_bad_input(code, err, out_dir, pattern):
    assert code == 2
    # progress lines ("[pfnav] ...") may precede it; the error itself is one line
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("[pfnav] ")]
    assert len(lines) == 1, err  # no traceback
    assert lines[0].startswith("pfnav")
    assert re.search(pattern, lines[0]), lines[0]
    assert not out_dir.exists()
    assert not [p for p in out_dir.parent.iterdir() if p.name.startswith(f".{out_dir.name}.")]


# -- help -------------------------------------------------------------------------------------
def test_python_m_pfnav_help_subprocess():
    res = subprocess.run(
        [sys.executable, "-m", "pfnav", "--help"], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0
    assert "plan" in res.stdout and "usage: pfnav" in res.stdout


def test_plan_help_documents_every_option_with_its_default(capsys):
    code, out, _ = _run(["plan", "--help"], capsys)
    assert code == 0
    plan = next(a for a in build_parser()._subparsers._group_actions[0].choices.values())
    for action in plan._actions:
        if action.dest == "help":
            continue
        assert action.option_strings[0] in out
        assert "default" in action.help or "Required" in action.help, action.option_strings
    code, out, _ = _run(["--help"], capsys)
    assert code == 0 and "plan" in out


# -- success ----------------------------------------------------------------------------------
def test_plan_on_a_csv_reaches_the_goal_and_writes_outputs(terrain_csv, tmp_path, capsys):
    out = tmp_path / "run"
    code, _, err = _run(_plan(terrain_csv, out), capsys)
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["path.csv", "plan.png", "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    for key in ("reached", "collided", "traversability", "length", "seconds", "solver_status"):
        assert key in summary
    assert summary["reached"] and not summary["collided"]
    assert summary["solver_status"] == "optimal"
    with open(out / "path.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["t", "x1", "x2", "u1", "u2"]
    data = np.array(rows[1:], dtype=float)
    assert np.allclose(data[0, 1:3], [1, 5])
    assert np.all(np.diff(data[:, 0]) > 0)
    assert np.hypot(data[-1, 1] - 5, data[-1, 2] - 1) <= 1.2 + 1e-9
    assert np.abs(data[:, 3:]).max() <= 1.0 + 1e-9  # --speed 1
    # the line integral is the path's: recompute it from path.csv
    from pfnav.baselines.path_metrics import line_integral
    from pfnav.world.terrain import GridTraversability

    b = GridTraversability(diagonal_hill(), (0, 6, 0, 6))
    assert summary["traversability"] == pytest.approx(line_integral(data[:, 1:3], b), rel=1e-3)
    # one progress line per stage, with its seconds, CPU seconds and peak memory
    for stage in (
        "terrain",
        "features",
        "resolution",
        "reachability",
        "baseline fast marching",
        "snapshots",
        "operators",
        "smallest feasible gamma",
        "solution",
        "closed loop",
        "plot",
    ):
        line = next(ln for ln in err.splitlines() if ln.startswith(f"[pfnav] {stage}"))
        if stage != "resolution":
            assert re.search(r"\d+\.\d\d s, \d+\.\d\d s CPU, peak \d+ MB", line), line
    assert "[pfnav] writing" in err
    assert "[pfnav] resolution: 10 x 10 RBFs (given (--rbf))" in err
    stages = summary["stages"]
    for name in ("read", "features", "reachability", "baseline", "snapshots", "operators"):
        assert set(stages[name]) == {"seconds", "cpu_seconds", "peak_mb", "peak_rss_mb"}
    for name in ("program", "solve", "closed_loop", "baseline_wait", "plot"):
        assert stages[name]["seconds"] >= 0 and stages[name]["peak_rss_mb"] > 0
    assert summary["peak_rss_mb"] >= max(st["peak_rss_mb"] for st in stages.values())
    # a second run replaces an earlier plan in the same directory
    code, _, _ = _run(_plan(terrain_csv, out, "--quiet"), capsys)
    assert code == 0


def test_npz_elevation_with_its_own_extent(tmp_path, capsys):
    a = np.linspace(0, 6, 16)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    elevation = 300 + 80 * np.exp(-((x1 - 3) ** 2 + (x2 - 3) ** 2) / 1.5)
    np.savez(tmp_path / "dem.npz", elevation=elevation.T, extent=np.array([0.0, 6.0, 0.0, 6.0]))
    out = tmp_path / "dem"
    code, _, err = _run(
        [
            "plan",
            "--terrain",
            tmp_path / "dem.npz",
            "--start",
            "1",
            "1",
            "--goal",
            "5",
            "5",
            "--goal-radius",
            "1.2",
            *FAST,
            "--out",
            out,
        ],
        capsys,
    )
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["terrain"]["kind"] == "elevation" and s["terrain"]["extent"] == [0, 6, 0, 6]
    assert s["reached"]


# -- bad input --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "cell, pattern",
    [
        (np.nan, "non-finite value nan at index \\(2, 3\\)"),
        (-0.5, "negative value -0.5 at index \\(2, 3\\)"),
    ],
)
def test_bad_cells(tmp_path, capsys, cell, pattern):
    a = diagonal_hill().T
    a[2, 3] = cell
    np.savetxt(tmp_path / "bad.csv", a, delimiter=",")
    out = tmp_path / "out"
    code, _, err = _run(_plan(tmp_path / "bad.csv", out), capsys)
    _assert_bad_input(code, err, out, pattern)


def test_wrong_files_and_shapes(tmp_path, capsys):
    out = tmp_path / "out"
    code, _, err = _run(_plan(tmp_path / "missing.csv", out), capsys)
    _assert_bad_input(code, err, out, "missing.csv' does not exist")
    (tmp_path / "map.txt").write_bytes(b"\x00\x01")
    code, _, err = _run(_plan(tmp_path / "map.txt", out), capsys)
    _assert_bad_input(code, err, out, "suffix '.txt'; expected one of .csv, .npy, .npz, .tif")
    (tmp_path / "map.tif").write_bytes(b"\x00\x01")
    code, _, err = _run(_plan(tmp_path / "map.tif", out), capsys)
    _assert_bad_input(code, err, out, "--extent .* does not apply to a .tif file")
    np.save(tmp_path / "line.npy", np.ones(9))
    code, _, err = _run(_plan(tmp_path / "line.npy", out), capsys)
    _assert_bad_input(code, err, out, "shape \\(9,\\); expected a 2-D grid")
    np.save(tmp_path / "cube.npy", np.ones((4, 4, 2)))
    code, _, err = _run(_plan(tmp_path / "cube.npy", out), capsys)
    _assert_bad_input(code, err, out, "shape \\(4, 4, 2\\); expected a 2-D grid")
    np.savez(tmp_path / "noext.npz", traversability=np.ones((5, 5)))
    code, _, err = _run(
        [
            "plan",
            "--terrain",
            tmp_path / "noext.npz",
            "--start",
            "1",
            "1",
            "--goal",
            "4",
            "4",
            "--out",
            out,
        ],
        capsys,
    )
    _assert_bad_input(code, err, out, "carries no extent; expected --extent")
    (tmp_path / "text.csv").write_text("a,b\nc,d\n")
    code, _, err = _run(_plan(tmp_path / "text.csv", out), capsys)
    _assert_bad_input(code, err, out, "cannot read .* as a numeric CSV grid")


@pytest.mark.parametrize(
    "start, goal, pattern",
    [
        (
            ("7", "1"),
            ("5", "1"),
            "start \\(7, 1\\) lies outside the terrain's extent \\[0, 6\\] x \\[0, 6\\]",
        ),
        (("1", "5"), ("5", "-0.5"), "goal \\(5, -0.5\\) lies outside the terrain's extent"),
    ],
)
def test_start_or_goal_outside_the_extent(terrain_csv, tmp_path, capsys, start, goal, pattern):
    out = tmp_path / "out"
    argv = [
        "plan",
        "--terrain",
        terrain_csv,
        "--extent",
        *EXTENT,
        "--start",
        *start,
        "--goal",
        *goal,
        *FAST,
        "--out",
        out,
    ]
    code, _, err = _run(argv, capsys)
    _assert_bad_input(code, err, out, pattern)


def test_start_or_goal_inside_an_obstacle(terrain_csv, tmp_path, capsys):
    out = tmp_path / "out"
    code, _, err = _run(_plan(terrain_csv, out, "--obstacle", "1.2", "4.8", "0.5"), capsys)
    _assert_bad_input(
        code, err, out, "start \\(1, 5\\) lies inside the obstacle centred at \\(1.2, 4.8\\)"
    )
    code, _, err = _run(
        _plan(terrain_csv, out, "--obstacle", "3", "3", "0.3", "5", "1.2", "0.4"), capsys
    )
    _assert_bad_input(
        code, err, out, "goal \\(5, 1\\) lies inside the obstacle centred at \\(5, 1.2\\)"
    )
    code, _, err = _run(_plan(terrain_csv, out, "--obstacle", "3", "3"), capsys)
    _assert_bad_input(code, err, out, "--obstacle got 2 numbers .* expected triples X Y R")


def test_goal_that_cannot_be_reached(terrain_csv, tmp_path, capsys):
    out = tmp_path / "out"
    wall = [
        "--obstacle",
        "3",
        "-0.5",
        "1.4",
        "--obstacle",
        "3",
        "2",
        "1.4",
        "--obstacle",
        "3",
        "4.5",
        "1.4",
        "--obstacle",
        "3",
        "6.5",
        "1.4",
    ]
    code, _, err = _run(_plan(terrain_csv, out, *wall), capsys)
    _assert_bad_input(code, err, out, "goal disc .* cannot be reached from start")


def test_infeasible_gamma(terrain_csv, tmp_path, capsys):
    out = tmp_path / "out"
    code, _, err = _run(_plan(terrain_csv, out, "--gamma", "0.001"), capsys)
    _assert_bad_input(
        code, err, out, "gamma=0.001 is infeasible: the smallest feasible gamma .* is about [0-9.]+"
    )
    code, _, err = _run(_plan(terrain_csv, out, "--gamma", "-1"), capsys)
    _assert_bad_input(code, err, out, "--gamma '-1'; expected a positive number or 'auto'")


def test_bad_options_are_one_line_errors(terrain_csv, tmp_path, capsys):
    out = tmp_path / "out"
    code, _, err = _run(
        ["plan", "--terrain", terrain_csv, "--goal", "1", "1", "--out", out], capsys
    )
    _assert_bad_input(code, err, out, "the following arguments are required: --start")
    code, _, err = _run(_plan(terrain_csv, out, "--rbf", "two"), capsys)
    _assert_bad_input(code, err, out, "--rbf 'two'; expected an integer >= 4 or 'auto'")
    code, _, err = _run(_plan(terrain_csv, out, "--goal-radius", "0.2"), capsys)
    _assert_bad_input(code, err, out, "goal radius 0.2 leaves no RBF centre")
    code, _, err = _run(_plan(terrain_csv, out, "--extent", "0", "6", "6", "0"), capsys)
    _assert_bad_input(code, err, out, "extent \\[0.0, 6.0, 6.0, 0.0\\]; expected XMIN < XMAX")
    code, _, err = _run(_plan(terrain_csv, out, "--baseline", "astar"), capsys)
    _assert_bad_input(
        code,
        err,
        out,
        "--baseline 'astar'; expected one of \\['fast_marching', 'grid_optimum', 'none'\\]",
    )
    for cells in ("1", "many"):
        code, _, err = _run(_plan(terrain_csv, out, "--baseline-cells", cells), capsys)
        _assert_bad_input(
            code, err, out, f"--baseline-cells '{cells}'; expected an integer >= 2 \\(cells a side"
        )


@pytest.mark.parametrize("baseline", ["fast_marching", "grid_optimum", "none"])
def test_each_baseline_on_uniform_b_costs_the_straight_line(tmp_path, capsys, baseline):
    """summary.json names the baseline and its seconds; on b = 0.3 everywhere its path is
    the straight line from the start to the goal disc, 0.3 (|goal - start| - r), for fast
    marching; the grid optimum's moves take 8 directions and it ends at a cell centre
    inside the disc."""
    np.savetxt(tmp_path / "flat.csv", np.full((41, 41), 0.3), delimiter=",")
    out = tmp_path / baseline
    argv = ["plan", "--terrain", tmp_path / "flat.csv", "--extent", 0, 10, 0, 10]
    argv += ["--start", 1, 2, "--goal", 9, 8, "--goal-radius", 2, *FAST, "--out", out]
    code, _, err = _run([*argv, "--baseline", baseline], capsys)
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    base = s["baseline"]
    assert base["name"] == baseline and base["seconds"] >= 0 and base["cpu_seconds"] >= 0
    assert f"[pfnav] baseline {base['label']}: " in err
    assert "baseline" in s["stages"] and s["seconds_per_stage"]["baseline"] >= 0
    straight = 0.3 * (10.0 - 2.0)
    if baseline == "none":
        assert "traversability" not in base and "none run" in err
        return
    assert base["reached"]
    if baseline == "fast_marching":
        assert base["traversability"] == pytest.approx(straight, rel=2e-3)
        assert "the map's 41 x 41 cells" in base["message"]
    else:
        # 8 directions: up to 1 / cos(22.5 deg) longer, and up to a cell's diagonal more
        bound = straight / np.cos(np.pi / 8) + 0.3 * 0.25 * 2**0.5
        assert straight - 1e-9 <= base["traversability"] <= bound
    assert base["excess"] == pytest.approx(s["traversability"] / base["traversability"] - 1)


def test_out_that_is_not_an_earlier_plan_is_refused(terrain_csv, tmp_path, capsys):
    out = tmp_path / "precious"
    out.mkdir()
    (out / "thesis.tex").write_text("keep me")
    code, _, err = _run(_plan(terrain_csv, out), capsys)
    _assert_refused(code, err, "exists and is not an earlier pfnav plan")
    assert sorted(p.name for p in out.iterdir()) == ["thesis.tex"]
    assert (out / "thesis.tex").read_text() == "keep me"
    # a summary.json that pfnav did not write does not make it a plan either
    (out / "summary.json").write_text('{"mine": true}')
    code, _, err = _run(_plan(terrain_csv, out), capsys)
    _assert_refused(code, err, "exists and is not an earlier pfnav plan")
    assert (out / "summary.json").read_text() == '{"mine": true}'
    (out / "summary.json").write_text("not json")
    code, _, err = _run(_plan(terrain_csv, out), capsys)
    _assert_refused(code, err, "exists and is not an earlier pfnav plan")
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = _run(_plan(terrain_csv, f), capsys)
    _assert_refused(code, err, "is a file; expected a directory path")
    assert f.read_text() == "x"


def _assert_refused(code, err, pattern):
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("[pfnav] ")]
    assert code == 2 and len(lines) == 1 and re.search(pattern, lines[0]), err


def test_rerun_keeps_the_users_files(terrain_csv, tmp_path, capsys):
    """Issue 11 item 6: a file the user added to DIR survives the next plan into DIR."""
    out = tmp_path / "run"
    code, _, err = _run(_plan(terrain_csv, out, "--quiet"), capsys)
    assert code == 0, err
    first = json.loads((out / "summary.json").read_text())
    assert first["written_by"] == "pfnav plan"
    assert first["outputs"] == ["path.csv", "plan.png", "summary.json"]
    (out / "notes.txt").write_text("my notes")
    (out / "sub").mkdir()
    (out / "sub" / "data.csv").write_text("1,2\n")
    (out / "path.geojson").write_text("user's own, not listed by the earlier plan")
    before = (out / "path.csv").read_text()
    # another resolution: another path (the value feedback's path does not depend on the seed
    # where the learned chain is the same)
    code, _, err = _run(_plan(terrain_csv, out, "--quiet", "--rbf", "12"), capsys)
    assert code == 0, err
    assert (out / "notes.txt").read_text() == "my notes"
    assert (out / "sub" / "data.csv").read_text() == "1,2\n"
    assert (out / "path.geojson").read_text().startswith("user's own")
    assert (out / "path.csv").read_text() != before  # pfnav's own output was replaced
    assert sorted(p.name for p in out.iterdir()) == [
        "notes.txt",
        "path.csv",
        "path.geojson",
        "plan.png",
        "sub",
        "summary.json",
    ]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".run.")]
    # a failed rerun (bad input) leaves the earlier plan and the user's files as they were
    summary = (out / "summary.json").read_text()
    code, _, _ = _run(_plan(terrain_csv, out, "--gamma", "-1"), capsys)
    assert code == 2
    assert (out / "summary.json").read_text() == summary
    assert (out / "notes.txt").read_text() == "my notes"


def test_obstacle_mask_from_npz_is_avoided_and_can_block(tmp_path, capsys):
    from pfnav.maps.grids import MaskObstacle

    a = np.linspace(0, 6, 25)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    wall = (np.abs(x1 - 3) < 0.3) & (x2 < 3.5)  # a wall with a gap above x2 = 3.5
    ext = np.array([0.0, 6.0, 0.0, 6.0])
    np.savez(
        tmp_path / "gap.npz",
        traversability=np.full((25, 25), 0.1),
        obstacle_mask=wall.T,
        extent=ext,
    )
    out = tmp_path / "gap"
    argv = [
        "plan",
        "--terrain",
        tmp_path / "gap.npz",
        "--start",
        "1",
        "1",
        "--goal",
        "5",
        "1",
        "--goal-radius",
        "1.2",
        *FAST,
        "--out",
        out,
    ]
    code, _, err = _run(argv, capsys)
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["reached"] and not s["collided"] and s["terrain"]["obstacle_mask_cells"] == 42
    path = np.loadtxt(out / "path.csv", delimiter=",", skiprows=1)[:, 1:3]
    assert not MaskObstacle(wall, ext).contains(path).any()
    assert path[:, 1].max() > 3.5  # it went through the gap
    full = np.abs(x1 - 3) < 0.3
    np.savez(
        tmp_path / "wall.npz",
        traversability=np.full((25, 25), 0.1),
        obstacle_mask=full.T,
        extent=ext,
    )
    out2 = tmp_path / "wall"
    argv[2], argv[-1] = tmp_path / "wall.npz", out2
    code, _, err = _run(argv, capsys)
    _assert_bad_input(code, err, out2, "cannot be reached from start")


def test_display_grid_pools_for_the_plot_only():
    from pfnav.cli_plan import display_grid

    v = np.arange(35.0).reshape(7, 5)
    np.testing.assert_array_equal(display_grid(v, 10, np.mean), v)
    pooled = display_grid(v, 3, np.mean)  # k = 3: blocks of 3 x 3, edge-padded
    assert pooled.shape == (3, 2)
    assert pooled[0, 0] == v[:3, :3].mean()
    mask = np.zeros((7, 5), bool)
    mask[6, 4] = True
    assert display_grid(mask, 3, np.any).tolist() == [[False, False], [False, False], [False, True]]


def test_a_noise_aware_plan_reports_its_predicted_collision_and_exit(terrain_csv, tmp_path, capsys):
    """--noise plans with the diffusion in the chain and runs the closed loop with it;
    --collision-probability bounds the predicted P(hit); summary.json has both predictions."""
    out = tmp_path / "noisy"
    code, _, err = _run(
        _plan(
            terrain_csv, out, "--noise", "0.05", "--collision-probability", "0.01", "--gamma", "4"
        ),
        capsys,
    )
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert 0 <= summary["predicted_collision_probability"] <= 0.01 * (1 + 1e-9)
    assert 0 < summary["predicted_exit_probability"] < 0.05  # the noise reaches the faces
    quiet = tmp_path / "quiet"
    assert _run(_plan(terrain_csv, quiet), capsys)[0] == 0
    calm = json.loads((quiet / "summary.json").read_text())
    assert calm["predicted_collision_probability"] == calm["predicted_exit_probability"] == 0
    bad = tmp_path / "bad"
    for extra, pattern in (
        (("--collision-probability", "1.5"), "--collision-probability '1.5'; expected a probab"),
        (("--noise", "-0.1"), "--noise '-0.1'; expected a number >= 0"),
        (("--noise", "0.1"), "--noise 0.1 with --gamma auto; expected a number --gamma G"),
        (
            ("--noise", "0.1", "--gamma", "4", "--operators", "ansdmd"),
            "--noise / --collision-probability with --operators ansdmd; expected --operators upwind",
        ),
    ):
        code, _, err = _run(_plan(terrain_csv, bad, *extra), capsys)
        _assert_bad_input(code, err, bad, pattern)


# -- the car's heading resolution (issue 21) --------------------------------------------------
def test_headings_sets_the_cars_heading_centres(terrain_csv, tmp_path, capsys):
    """``--headings 16``: the basis has 16 heading centres (summary.json's basis_shape and
    the resolution line), and without a start heading the closed loop runs from each of them
    (n_runs); the point ignores the option, as it does --turning-radius."""
    car = ["--vehicle", "dubins", "--baseline", "none"]
    out = tmp_path / "car16"
    code, _, err = _run(_plan(terrain_csv, out, *car, "--headings", "16"), capsys)
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["basis_shape"] == [10, 10, 16]
    assert summary["n_runs"] == 16
    assert "resolution: 10 x 10 x 16 RBFs" in err
    default = tmp_path / "car8"
    assert _run(_plan(terrain_csv, default, *car, "--start", "1", "5", "-90"), capsys)[0] == 0
    assert json.loads((default / "summary.json").read_text())["basis_shape"] == [10, 10, 8]
    point = tmp_path / "point"
    code, _, err = _run(_plan(terrain_csv, point, "--headings", "16"), capsys)
    assert code == 0, err
    assert json.loads((point / "summary.json").read_text())["basis_shape"] == [10, 10]
    bad = tmp_path / "bad"
    for value in ("3", "8.5", "many"):
        code, _, err = _run(_plan(terrain_csv, bad, *car, "--headings", value), capsys)
        _assert_bad_input(
            code, err, bad, f"--headings '{value}'; expected an integer >= 4 \\(RBF centres"
        )
