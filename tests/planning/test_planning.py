"""pfnav.planning end to end on real map files: the Jacksboro DEM as NPZ and as GeoTIFF."""

import json
import re

import numpy as np
import pytest
import rasterio
from matplotlib import cbook
from pyproj import Transformer
from rasterio.transform import from_origin

from pfnav.cli import main
from pfnav.errors import InputError
from pfnav.maps.grids import load_jacksboro_dem
from tests.map_files import diagonal_hill

UTM16 = "EPSG:32616"
SMALL = ["--rbf", "20", "--samples-per-rbf", "40", "--quiet"]


def _run(argv):
    return main([str(a) for a in argv])


@pytest.fixture(scope="module")
def jacksboro_geotiff(tmp_path_factory):
    """matplotlib's DEM written as a north-up GeoTIFF in UTM zone 16 N with the cells of
    pfnav's NPZ reading (same spacing, in metres), its south-west cell centre at the UTM
    coordinates of the DEM's south-west corner."""
    g = load_jacksboro_dem()  # km east/north of the south-west cell centre
    with np.load(cbook.get_sample_data("jacksboro_fault_dem.npz", asfileobj=False)) as f:
        lon0, lat0 = float(f["xmin"]), float(min(f["ymin"], f["ymax"]))
    e0, n0 = Transformer.from_crs("EPSG:4326", UTM16, always_xy=True).transform(lon0, lat0)
    d1, d2 = (1000 * s for s in g.spacing)
    n1, n2 = g.shape
    raster = g.values.T[::-1]  # rows from the north, columns from the west
    path = tmp_path_factory.mktemp("jacksboro") / "jacksboro_utm.tif"
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=n2,
        width=n1,
        count=1,
        dtype="float64",
        crs=UTM16,
        transform=from_origin(e0 - d1 / 2, n0 + (n2 - 1) * d2 + d2 / 2, d1, d2),
    ) as ds:
        ds.write(raster, 1)
    return path, np.array([e0, n0]), max(g.spacing)


@pytest.mark.slow
def test_jacksboro_geotiff_in_utm_plans_the_npz_path(jacksboro_geotiff, tmp_path):
    tif, origin, cell_km = jacksboro_geotiff
    npz = cbook.get_sample_data("jacksboro_fault_dem.npz", asfileobj=False)
    start, goal = np.array([15.0, 2.0]), np.array([15.0, 30.0])  # km
    km = tmp_path / "npz"
    code = _run(
        ["plan", "--terrain", npz, "--lonlat", "--start", *start, "--goal", *goal]
        + ["--goal-radius", 3, "--speed", 0.005, *SMALL, "--out", km]
    )
    assert code == 0
    m = tmp_path / "tif"
    code = _run(
        ["plan", "--terrain", tif, "--start", *(origin + 1000 * start)]
        + ["--goal", *(origin + 1000 * goal), "--goal-radius", 3000, "--speed", 5, *SMALL]
        + ["--out", m]
    )
    assert code == 0
    a = np.loadtxt(km / "path.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(m / "path.csv", delimiter=",", skiprows=1)
    b_km = (b[:, 1:3] - origin) / 1000
    k = min(len(a), len(b))
    assert abs(len(a) - len(b)) <= 2
    assert np.max(np.hypot(*(a[:k, 1:3] - b_km[:k]).T)) < cell_km  # within a cell
    sa = json.loads((km / "summary.json").read_text())
    sb = json.loads((m / "summary.json").read_text())
    assert sa["reached"] and sb["reached"]
    assert sb["traversability"] == pytest.approx(1000 * sa["traversability"], rel=1e-3)
    assert sb["time"] == pytest.approx(sa["time"], rel=1e-3)
    assert sb["terrain"]["crs"] == UTM16 and sb["terrain"]["units"] == "m"
    gj = json.loads((m / "path.geojson").read_text())
    assert gj["crs"]["properties"]["name"] == "urn:ogc:def:crs:EPSG::32616"
    assert not (km / "path.geojson").exists()  # the NPZ has no CRS


# -- vehicles and operator backends ----------------------------------------------------------------
@pytest.fixture
def hill_csv(tmp_path):
    path = tmp_path / "hill.csv"
    np.savetxt(path, diagonal_hill().T, delimiter=",")
    return path


def _bad(argv, capsys, out, pattern):
    import re

    code = _run(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert re.search(pattern, err[0]), err[0]
    assert not out.exists()


@pytest.mark.slow
def test_dubins_with_a_turning_radius_reaches_within_its_curvature(hill_csv, tmp_path):
    out = tmp_path / "car"
    argv = ["plan", "--terrain", hill_csv, "--extent", 0, 6, 0, 6, "--goal-radius", 1.2]
    argv += ["--rbf", 10, "--quiet", "--out", out, "--vehicle", "dubins"]
    argv += ["--start", 1, 5, -90, "--goal", 5, 1, "--yaw-rate", 2, "--turning-radius", 0.5]
    assert _run(argv) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["vehicle"] == "dubins" and s["operators"] == "upwind"
    assert s["reached"] and not s["collided"] and s["n_runs"] == 1
    assert s["curvature_bound"] == 2.0 and s["max_curvature"] <= 2.0
    with open(out / "path.csv") as f:
        header = f.readline().strip().split(",")
    assert header == ["t", "x1", "x2", "heading_deg", "u1", "u2"]
    data = np.loadtxt(out / "path.csv", delimiter=",", skiprows=1)
    assert data[0, 3] == pytest.approx(-90.0)  # the start heading
    assert np.all(data[:, 4] >= 0) and np.abs(data[:, 4]).max() <= 1 + 1e-9  # forward, speed 1
    assert np.abs(data[:, 5]).max() <= 2 + 1e-9  # yaw rate
    # the path follows its headings: dx = s (cos th, sin th) dt with 0 <= s <= 1 (RK4
    # evaluates the law at its stages, and the value feedback may pick another candidate
    # there than the recorded one: the speed within a step is a mixture of candidates)
    dt = np.diff(data[:, 0])
    th = np.radians(data[:-1, 3])
    ahead = np.column_stack([np.cos(th), np.sin(th)])
    dx = np.diff(data[:, 1:3], axis=0)
    along = np.einsum("kd,kd->k", dx, ahead)
    across = dx[:, 0] * ahead[:, 1] - dx[:, 1] * ahead[:, 0]
    atol = 2 * dt.max() ** 2 * 2
    assert np.all(np.abs(across) <= atol) and np.all(along >= -atol)
    assert np.all(along <= dt * (1 + 1e-9) + atol)
    kappa = np.abs(data[:, 5]) / np.maximum(data[:, 4], 1e-300)
    assert kappa[data[:, 5] != 0].max() <= 2.0


@pytest.mark.slow
def test_point_vehicle_on_the_upwind_chain(hill_csv, tmp_path):
    out = tmp_path / "chain"
    argv = ["plan", "--terrain", hill_csv, "--extent", 0, 6, 0, 6, "--goal-radius", 1.2]
    argv += ["--rbf", 10, "--quiet", "--out", out, "--start", 1, 5, "--goal", 5, 1]
    assert _run([*argv, "--operators", "upwind"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["operators"] == "upwind" and s["vehicle"] == "point" and s["reached"]
    # auto on the chain as on Galerkin: gamma_factor x the smallest feasible gamma (its LP;
    # the point's factor is 1.01)
    assert s["gamma"] == pytest.approx(1.01 * s["min_gamma"], rel=1e-6)
    assert s["max_abs_u"] <= 1.0 + 1e-9


def test_bad_vehicle_input(hill_csv, tmp_path, capsys):
    out = tmp_path / "out"
    base = ["plan", "--terrain", hill_csv, "--extent", 0, 6, 0, 6, "--goal-radius", 1.2]
    base += ["--rbf", 10, "--quiet", "--out", out, "--goal", 5, 1]
    car = [*base, "--vehicle", "dubins"]
    _bad([*car, "--start", 1, 5, "nan"], capsys, out, "--start heading nan; expected a finite")
    _bad([*car, "--start", 1, 5, "--turning-radius", 0], capsys, out, "--turning-radius 0.0;")
    _bad([*car, "--start", 1, 5, "--turning-radius", -1], capsys, out, "expected a positive")
    _bad(
        [*car, "--start", 1, 5, "--turning-radius", 1, "--reverse"],
        capsys,
        out,
        "--reverse with --turning-radius; expected one of them",
    )
    _bad([*car, "--start", 1, 5, "--yaw-rate", "inf"], capsys, out, "--yaw-rate inf;")
    _bad([*car, "--start", 1, 5, "--operators", "ansdmd"], capsys, out, "expected upwind")
    _bad([*base, "--start", 1, 5, 30], capsys, out, "heading was given for --vehicle point")
    _bad([*base, "--start", 1, 5, 3, 4], capsys, out, "expected X Y or X Y HEADING")


def test_cli_options_are_the_settings_fields():
    """Each flagged PlanSettings field is one option with the field's default and help."""
    import dataclasses

    from pfnav.cli import build_parser
    from pfnav.planning import PlanSettings

    plan = build_parser()._subparsers._group_actions[0].choices["plan"]
    by_dest = {a.dest: a for a in plan._actions}
    flagged = [f for f in dataclasses.fields(PlanSettings) if f.metadata.get("flag")]
    assert {f.name for f in flagged} >= {"n_rbf", "vehicle", "operators", "turning_radius"}
    for f in flagged:
        action = by_dest[f.name]
        assert action.option_strings == [f.metadata["flag"]]
        assert action.default == f.default
        assert action.help.startswith(f.metadata["help"]) and "(default: " in action.help


def test_heading_disc_and_dubins_starts():
    from pfnav.planning import DubinsVehicle, HeadingDisc, PlanningFrame, PlanSettings
    from pfnav.world.sets import Disc

    goal = HeadingDisc(Disc((0.0, 0.0), 1.0), np.pi, np.radians(22.5))
    x = np.array([[0.5, 0, -np.pi + 0.1], [0.5, 0, np.pi - 0.3], [0.5, 0, 0.0], [2, 0, np.pi]])
    np.testing.assert_array_equal(goal.contains(x), [True, True, False, False])
    assert goal.contains(x[3:], margin=1.5)[0]  # the margin acts on the disc only
    car = DubinsVehicle(PlanSettings(vehicle="dubins"), PlanningFrame(np.zeros(2), 2.0, 3.0))
    starts = car.starts(np.array([1.0, 2.0]), None)
    assert starts.shape == (8, 3)
    np.testing.assert_allclose(np.diff(starts[:, 2]), np.pi / 4)
    np.testing.assert_allclose(car.starts(np.array([1.0, 2.0]), 90.0), [[1, 2, np.pi / 2]])
    # frame: u1 scaled by 1/speed, u2 by 1/(scale speed)
    np.testing.assert_allclose(car.control_bound(), [1.0, 1.0 / 6.0])
    np.testing.assert_allclose(car.control_scale(), [3.0, 6.0])


def test_operator_backend_choice():
    from pfnav.errors import InputError
    from pfnav.planning import (
        DubinsVehicle,
        PlanMethod,
        PlanningFrame,
        PlanSettings,
        PointVehicle,
    )

    frame = PlanningFrame(np.zeros(2), 1.0, 1.0)
    point = PointVehicle(PlanSettings(), frame)
    default = PlanMethod(point.default_operators, PlanSettings(), point)
    # the point's default is the chain by policy iteration (the suite's and the sweep's path)
    assert default.method == "upwind" and default.via == "policy_iteration"
    for name in ("ansdmd", "edmd", "nsdmd", "upwind"):
        method = PlanMethod(name, PlanSettings(operators=name), point)
        assert method.method == name
        assert method.via == ("policy_iteration" if name == "upwind" else "conic")
    assert PlanMethod("upwind", PlanSettings(solve_via="conic"), point).via == "conic"
    with pytest.raises(InputError, match="not a Markov decision problem"):
        PlanMethod("ansdmd", PlanSettings(solve_via="policy_iteration"), point)
    car_settings = PlanSettings(vehicle="dubins")
    car = DubinsVehicle(car_settings, frame)
    car_method = PlanMethod(car.default_operators, car_settings, car)
    # the forward-only car's program is an MDP too (its lost mass charged, the smallest
    # gamma that of the least-loss policies): policy iteration, and 1.01 x the smallest gamma
    assert car_method.method == "upwind" and car_method.via == "policy_iteration"
    assert car.default_gamma_factor == 1.01
    assert (
        PlanMethod("upwind", PlanSettings(vehicle="dubins", solve_via="conic"), car).via == "conic"
    )
    with pytest.raises(InputError, match="--operators edmd for --vehicle dubins"):
        PlanMethod("edmd", PlanSettings(vehicle="dubins", operators="edmd"), car)
    with pytest.raises(InputError, match="--operators 'dmd'"):
        PlanMethod("dmd", PlanSettings(operators="dmd"), point)


# -- --rbf auto and --budget (issue 10 item 4) --------------------------------------------------
def _flat(n=41, extent=(0.0, 10.0, 0.0, 10.0)):
    return np.full((n, n), 0.2), extent


def test_auto_resolution_bounds():
    from pfnav.learning.basis import spacing_of
    from pfnav.planning import BASE_N_RBF, PlanSettings, basis_shape, choose_resolution

    values, ext = _flat()
    blocked = np.zeros(values.shape, bool)

    def pick(**kw):
        s = PlanSettings(**kw)
        return choose_resolution(s, ext, values.shape, (1, 1), (9, 9), blocked, "ansdmd")

    assert pick().n_rbf == BASE_N_RBF
    # a tiny budget picks fewer centres than a big one, and says so
    tiny, big = pick(budget=2.0), pick(budget=1000.0)
    assert 4 <= tiny.n_rbf < big.n_rbf == BASE_N_RBF
    assert tiny.predicted_seconds <= 2.0 and "budget 2 s allows" in tiny.describe()
    # the goal radius: a sink one spacing deep inside the goal disc
    choice = pick(goal_radius=0.6)
    assert (
        choice.n_rbf > BASE_N_RBF and spacing_of(ext, basis_shape(ext, choice.n_rbf)) <= 0.3 + 1e-12
    )
    assert (
        spacing_of(ext, basis_shape(ext, choice.n_rbf - 1)) > 0.3
        and "goal radius 0.6 needs" in choice.describe()
    )
    # a map with fewer cells than the base: no finer basis than the map
    assert pick().n_rbf == BASE_N_RBF
    small = choose_resolution(PlanSettings(), ext, (12, 9), (1, 1), (9, 9), blocked, "ansdmd")
    assert small.n_rbf == 12
    # the car counts its headings and has its own cost model
    from pfnav.planning import basis_shape, predicted_seconds

    def car_choice(budget, **settings):
        s = PlanSettings(vehicle="dubins", budget=budget, **settings)
        return choose_resolution(s, ext, values.shape, (1, 1), (9, 9), blocked, "upwind")

    car = car_choice(30.0)
    assert car.n_basis == 8 * np.prod(basis_shape(ext, car.n_rbf))
    assert car.predicted_seconds == predicted_seconds("dubins", "upwind", car.n_basis) <= 30.0
    # --headings 16: twice the centres per position (the same 25 a side within 30 s, 9
    # instead of 13 within 10 s)
    car16 = car_choice(30.0, n_headings=16)
    assert car16.n_basis == 16 * np.prod(basis_shape(ext, car16.n_rbf))
    assert car16.n_rbf == car.n_rbf and car16.n_basis == 2 * car.n_basis
    assert car16.predicted_seconds == predicted_seconds("dubins", "upwind", car16.n_basis) <= 30
    tight = [car_choice(10.0, n_headings=n) for n in (8, 16)]
    assert tight[1].n_rbf < tight[0].n_rbf and tight[1].predicted_seconds <= 10.0
    # the goal's bound is hard: a budget below it is refused, naming both
    with pytest.raises(InputError, match="--budget 1 s allows at most .* goal radius 0.2 needs"):
        pick(goal_radius=0.2, budget=1.0)


def test_auto_resolution_sees_the_narrowest_passage():
    from pfnav.learning.basis import spacing_of
    from pfnav.planning import PlanSettings, basis_shape, choose_resolution

    n, ext = 201, (0.0, 10.0, 0.0, 10.0)
    a = np.linspace(0, 10, n)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    wall = (np.abs(x1 - 5) < 0.5) & ((x2 < 6.0) | (x2 > 6.8))  # a gap 0.8 wide
    s = PlanSettings()
    choice = choose_resolution(s, ext, wall.shape, (1, 1), (9, 1), wall, "ansdmd")
    assert "narrowest passage" in choice.describe()
    # clearance ~0.4: spacing <= 0.4 / (1 margin + 1) = 0.2
    assert 0.17 <= spacing_of(ext, basis_shape(ext, choice.n_rbf)) <= 0.2
    open_map = choose_resolution(s, ext, wall.shape, (1, 1), (4, 1), wall, "ansdmd")
    assert open_map.n_rbf < choice.n_rbf  # start and goal on one side: a wide passage


def test_bad_rbf_and_budget_values_exit_2(tmp_path, capsys):
    np.savetxt(tmp_path / "flat.csv", np.full((10, 10), 0.3), delimiter=",")
    base = ["plan", "--terrain", tmp_path / "flat.csv", "--extent", 0, 10, 0, 10]
    base += ["--start", 1, 1, "--goal", 9, 9]
    out = tmp_path / "out"
    for extra, pattern in [
        (["--budget", "-1"], "--budget '-1'; expected a positive number of seconds"),
        (["--budget", "nan"], "--budget 'nan'; expected a positive number of seconds"),
        (["--rbf", "0"], "--rbf '0'; expected an integer >= 4 or 'auto'"),
        (["--rbf", "foo"], "--rbf 'foo'; expected an integer >= 4 or 'auto'"),
    ]:
        _bad([*base, *extra], capsys, out, pattern)


@pytest.mark.parametrize("name", ["grid_optimum", "fast_marching"])
def test_baseline_in_a_separate_process_equals_the_inline_search(name):
    from pfnav.planning import BASELINES, BaselineSearch, PlanSettings

    reference = BASELINES[name](PlanSettings())
    values, ext = _flat(61)
    values = values + np.linspace(0, 1, 61)[:, None] * np.linspace(1, 0, 61)[None, :]
    blocked = np.zeros(values.shape, bool)
    blocked[20:40, 10:50] = True
    args = (reference, values, ext, np.array([1.0, 1.0]), np.array([9.0, 9.0]), 1.0, blocked)
    inline = BaselineSearch(*args, background=False)
    child = BaselineSearch(*args, background=True)
    try:
        (p0, r0), (p1, r1) = inline.result(), child.result()
    finally:
        child.close()
    assert p0.planner == name
    np.testing.assert_array_equal(p0.path, p1.path)
    assert p0.objective == p1.objective and p0.reached
    assert r0.name == "baseline" and r1.name == "baseline_process"
    assert r1.seconds > 0 and r1.peak_rss_mb > 0
    # the search's own InputError comes back from the child
    bad = BaselineSearch(
        reference, values, ext, np.array([1.0, 1.0]), np.array([9.0, 9.0]), -1.0, blocked, True
    )
    with pytest.raises(InputError, match="goal_radius -1.0; expected a finite number >= 0"):
        bad.result()
    bad.close()


@pytest.mark.slow
def test_goal_radius_0_6_on_a_10_by_10_map_plans_with_rbf_auto(tmp_path, capsys):
    """Issue 10 item 4: refused at the old default of 25 RBFs, planned by --rbf auto."""
    a = np.linspace(0, 10, 41)
    hill = 0.1 + 0.8 * np.exp(-((a[:, None] - 5) ** 2 + (a[None, :] - 5) ** 2) / 4)
    np.savetxt(tmp_path / "hill.csv", hill.T, delimiter=",")
    out = tmp_path / "auto"
    argv = ["plan", "--terrain", tmp_path / "hill.csv", "--extent", 0, 10, 0, 10]
    argv += ["--start", 1, 1, "--goal", 9, 8, "--goal-radius", 0.6, "--out", out]
    code = main([str(x) for x in argv])
    err = capsys.readouterr().err
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["reached"] and not s["collided"]
    assert s["basis_shape"][0] > 25 and s["resolution"].startswith("auto: ")
    assert "goal radius 0.6 needs" in s["resolution"]
    assert re.search(r"\[pfnav\] resolution: \d+ x \d+ RBFs \(auto: ", err)
    for name in ("read", "features", "reachability", "operators", "program", "solve"):
        assert s["stages"][name]["cpu_seconds"] >= 0 and s["stages"][name]["peak_rss_mb"] > 0
    argv25 = [*argv[:-1], tmp_path / "fixed", "--rbf", "25"]
    assert main([str(x) for x in argv25]) == 2
    assert "goal radius 0.6 leaves no RBF centre" in capsys.readouterr().err


@pytest.mark.slow
def test_average_map_quadrature_sees_the_cell_means():
    """map_quadrature="average": the program sees a fine checkerboard as its mean (the
    smallest feasible gamma of the constant 0.5 map); on a map coarser than the quadrature
    it is the bilinear sample, the default."""
    from pfnav.planning import PlanSettings, plan_to_goal

    ext, start, goal = (0.0, 6.0, 0.0, 6.0), (1.0, 1.0), (5.0, 5.0)
    i = np.arange(400)
    checker = ((i[:, None] + i[None, :]) % 2).astype(float)  # 0 / 1 cell by cell

    def min_gamma(values, how):
        s = PlanSettings(n_rbf=8, goal_radius=1.5, map_quadrature=how)
        plan, _ = plan_to_goal(values, ext, start, goal, settings=s, log=None)
        return plan.min_gamma

    flat = min_gamma(np.full((400, 400), 0.5), "average")
    assert min_gamma(checker, "average") == pytest.approx(flat, rel=0.03)
    coarse = 0.2 + np.add.outer(np.linspace(0, 1, 9), np.linspace(0, 0.5, 9))
    assert min_gamma(coarse, "average") == pytest.approx(min_gamma(coarse, "sample"), rel=1e-6)


def test_each_baseline_through_a_wall_with_a_gap():
    """Every planner of BASELINES on b = 0.5 with a wall along x1 = 5 open at x2 in
    [6.5, 7.5]: the path goes through the gap, at the cost of the two straight segments
    (the grid optimum's 8 directions and cell centres add a little), none gives no path."""
    from pfnav.baselines.path_metrics import line_integral
    from pfnav.planning import BASELINES, PlanSettings
    from pfnav.world.terrain import GridTraversability, grid_axes

    n, ext = 201, (0.0, 10.0, 0.0, 10.0)
    x1, x2 = np.meshgrid(*grid_axes((n, n), ext), indexing="ij")
    wall = (np.abs(x1 - 5) < 0.2) & (np.abs(x2 - 7) > 0.5)
    values = np.full((n, n), 0.5)
    start, goal, r = np.array([2.0, 3.0]), np.array([8.0, 3.0]), 0.5
    # the taut string around the gap's lower corners (x1 = 5 -+ 0.2, x2 = 6.5)
    ideal = 0.5 * (2 * np.hypot(2.8, 3.5) + 0.4 - r)
    b = GridTraversability(values, ext)
    settings = PlanSettings(baseline_cells=51)  # the 201 cells pooled 4 x 4
    for name, baseline in BASELINES.items():
        path = baseline(settings).search(values, ext, start, goal, r, wall)
        if name == "none":
            assert path is None
            continue
        cost = line_integral(path.path, b)
        assert path.reached and ideal * (1 - 1e-2) <= cost <= ideal * 1.05, (name, cost, ideal)
        at_wall = path.path[np.argmin(np.abs(path.path[:, 0] - 5))]
        assert 6.5 <= at_wall[1] <= 7.5, name


def test_bad_baseline_settings_are_input_errors_before_any_learning():
    from pfnav.planning import PlanSettings, plan_to_goal

    with pytest.raises(InputError, match="--baseline 'mcp'; expected one of"):
        PlanSettings(baseline="mcp").check()
    with pytest.raises(InputError, match="--baseline-cells 0; expected an integer >= 2"):
        PlanSettings(baseline_cells=0).check()
    lines = []
    # cells of 2.5: fast marching on at most 2 cells a side cannot resolve a disc of 2
    settings = PlanSettings(n_rbf=25, goal_radius=2.0, baseline_cells=2)
    values, ext = np.full((5, 5), 0.3), (0.0, 10.0, 0.0, 10.0)
    with pytest.raises(InputError, match="goal radius 2 for fast marching on a map 10 x 10"):
        plan_to_goal(values, ext, (1, 1), (9, 9), settings=settings, log=lines.append)
    assert not any(line.startswith("snapshots") for line in lines)
    # the same task with the grid optimum passes the check (and plans)
    settings = PlanSettings(n_rbf=10, goal_radius=2.0, baseline="grid_optimum")
    plan, path = plan_to_goal(values, ext, (1, 1), (9, 9), settings=settings, log=None)
    assert path.planner == "grid_optimum" and "baseline" in plan.stages
