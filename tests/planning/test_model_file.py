"""Learned models in files (pfnav.planning.model_file, pfnav.cli_model): written in one
process, planned with in another, refused where map and model disagree."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pfnav.cli import main
from pfnav.errors import InputError
from pfnav.learning import backends
from pfnav.planning import Planner
from pfnav.planning.model_file import PlanModel

EXTENT = (0.0, 8.0, 0.0, 8.0)


def _hills(n=30):
    a = np.linspace(EXTENT[0], EXTENT[1], n)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    return 0.1 + np.exp(-((x1 - 4) ** 2 + (x2 - 4.5) ** 2) / 2.0)


def test_a_model_written_here_plans_in_another_process_as_here(tmp_path):
    path = tmp_path / "model.npz"
    planner = Planner(n_rbf=16, baseline="none").fit(EXTENT)
    planner.save_model(path)
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind
    b = _hills()
    np.save(tmp_path / "b.npy", b)
    here = planner.plan(b, EXTENT, (1, 1), (7, 7), goal_radius=1.2)
    script = (
        "import sys, numpy as np\n"
        "from pfnav.planning import Planner\n"
        "p = Planner(baseline='none').load_model(sys.argv[1])\n"
        "lines = []\n"
        "plan = p.plan(np.load(sys.argv[2]), (0, 8, 0, 8), (1, 1), (7, 7), goal_radius=1.2,"
        " log=lines.append)\n"
        "assert not any(line.startswith('snapshots') for line in lines), lines\n"
        "print(repr(plan.solution.objective))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script, str(path), str(tmp_path / "b.npy")],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert float(out.stdout) == here.solution.objective
    # the file is the backend's own npz as well
    model = backends.load_model(path)
    assert model.n_basis == 16 * 16
    loaded = PlanModel.load(path)
    assert loaded.key == planner.model_.key and loaded.n_samples == here.n_samples


def test_map_and_model_must_agree(tmp_path):
    path = tmp_path / "model.npz"
    Planner(n_rbf=16).fit(EXTENT).save_model(path)
    with pytest.raises(InputError, match=r"seed is 3 but the model .* seed 0"):
        Planner(seed=3).load_model(path)
    with pytest.raises(InputError, match=r"--rbf is 20 but the model .* 16 centres"):
        Planner(n_rbf=20).load_model(path)
    planner = Planner(baseline="none").load_model(path)
    assert planner.settings.n_rbf == 16
    wide = np.ones((30, 15))
    with pytest.raises(InputError, match=r"gives a 16 x 8 basis .* model .* 16 x 16 basis"):
        planner.plan(wide, (0, 8, 0, 4), (1, 1), (7, 3), goal_radius=1.2)
    # the same aspect ratio elsewhere and larger is the same model in the planning frame
    far = planner.plan(_hills(), (100, 180, 0, 80), (110, 10), (170, 70), goal_radius=12)
    assert far.reached
    (tmp_path / "other.npz").write_bytes(b"not a model")
    with pytest.raises(InputError, match="not an .npz archive"):
        PlanModel.load(tmp_path / "other.npz")
    np.savez(tmp_path / "bare.npz", a=np.zeros(2))
    with pytest.raises(InputError, match="no 'pfnav_model' record"):
        PlanModel.load(tmp_path / "bare.npz")
    with pytest.raises(InputError, match="expected a path ending in .npz"):
        planner.save_model(tmp_path / "model.bin")
    with pytest.raises(InputError, match="before any fit or plan"):
        Planner().save_model(tmp_path / "x.npz")


def test_pfnav_fit_and_plan_with_the_model(tmp_path, capsys):
    model = tmp_path / "m.npz"
    terrain = tmp_path / "b.npy"
    np.save(terrain, _hills())
    assert main(["fit", "--extent", "0", "8", "0", "8", "--rbf", "16", "--model", str(model)]) == 0
    assert "fit: 16 x 16 RBFs, upwind, point" in capsys.readouterr().err
    common = ["plan", "--terrain", str(terrain), "--extent", "0", "8", "0", "8",
              "--orientation", "ij", "--start", "1", "1", "--goal", "7", "7",
              "--goal-radius", "1.2", "--baseline", "none"]  # fmt: skip
    status = main([*common, "--model", str(model), "--out", str(tmp_path / "a")])
    err = capsys.readouterr().err
    assert status == 0
    assert "reusing its operators" in err and "snapshots:" not in err
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["model"]["file"] == str(model)
    assert summary["model"]["reused"] == ["snapshots", "operators"]
    assert "snapshots" not in summary["stages"] and "operators" not in summary["stages"]
    # a plan that learns writes its model; planning with it gives the same plan
    saved = tmp_path / "saved.npz"
    args = [*common, "--rbf", "16", "--out", str(tmp_path / "b"), "--save-model", str(saved)]
    assert main(args) == 0
    again = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert again["model"]["saved"] == str(saved)
    assert again["traversability"] == summary["traversability"]
    assert PlanModel.load(saved).key == PlanModel.load(model).key
    # a model option that disagrees with the model is bad input
    capsys.readouterr()
    status = main([*common, "--model", str(model), "--seed", "2", "--out", str(tmp_path / "c")])
    assert status == 2
    assert "seed is 2 but the model" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()
    assert (
        main(["fit", "--extent", "0", "8", "0", "8", "--rbf", "auto", "--model", str(model)]) == 2
    )


def test_an_option_given_with_its_default_value_is_not_replaced_by_the_model(tmp_path, capsys):
    """``--seed 0`` (the default) against a model fitted with seed 3 is a disagreement, not
    an option to take from the model (the model's values had replaced every option equal
    to its default, given or not)."""
    model = tmp_path / "m.npz"
    fit = ["fit", "--extent", "0", "8", "0", "8", "--rbf", "16", "--seed", "3"]
    assert main([*fit, "--model", str(model)]) == 0
    np.save(tmp_path / "b.npy", _hills())
    common = ["plan", "--terrain", str(tmp_path / "b.npy"), "--extent", "0", "8", "0", "8",
              "--orientation", "ij", "--start", "1", "1", "--goal", "7", "7",
              "--goal-radius", "1.2", "--baseline", "none", "--model", str(model)]  # fmt: skip
    capsys.readouterr()
    assert main([*common, "--seed", "0", "--out", str(tmp_path / "a")]) == 2
    assert "seed is 0 but the model" in capsys.readouterr().err
    assert not (tmp_path / "a").exists()
    # not given: the model's seed 3 (a seed of 0 would be refused as above)
    assert main([*common, "--out", str(tmp_path / "b")]) == 0
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["model"]["file"] == str(model)


def test_a_cars_model_keeps_its_headings(tmp_path, capsys):
    """``pfnav fit --headings 12`` writes a 16 x 16 x 12 car model; ``pfnav plan --model``
    takes its headings when --headings is not given and refuses another number given."""
    model = tmp_path / "car.npz"
    fit = ["fit", "--extent", "0", "8", "0", "8", "--rbf", "8", "--vehicle", "dubins"]
    assert main([*fit, "--headings", "12", "--model", str(model)]) == 0
    assert "fit: 8 x 8 x 12 RBFs, upwind, dubins" in capsys.readouterr().err
    assert PlanModel.load(model).settings["n_headings"] == 12
    np.save(tmp_path / "b.npy", _hills())
    common = ["plan", "--terrain", str(tmp_path / "b.npy"), "--extent", "0", "8", "0", "8",
              "--orientation", "ij", "--start", "1", "1", "0", "--goal", "7", "7",
              "--goal-radius", "2.5", "--baseline", "none", "--model", str(model)]  # fmt: skip
    main([*common, "--out", str(tmp_path / "a")])  # reached or not: the model's basis
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["basis_shape"] == [8, 8, 12] and summary["model"]["basis_shape"] == [8, 8, 12]
    capsys.readouterr()
    assert main([*common, "--headings", "8", "--out", str(tmp_path / "b")]) == 2
    assert "n_headings is 8 but the model" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()
