"""The README's results tables are the committed artefacts' (tools/render_readme.py)."""

import importlib.util
import shutil
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("render_readme", ROOT / "tools" / "render_readme.py")
render_readme = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(render_readme)


def test_committed_readme_matches_the_committed_artefacts():
    text = render_readme.README.read_text()
    assert render_readme.render(text) == text, "run: python tools/render_readme.py"


def test_every_renderer_has_its_block_once():
    text = render_readme.README.read_text()
    names = [m.group("name") for m in render_readme.BLOCK.finditer(text)]
    assert sorted(names) == sorted(render_readme.TABLES)


def test_a_changed_artefact_changes_the_readme(tmp_path):
    """The check can fail: a different A* cost in figures/ gives a different README."""
    figures = tmp_path / "figures"
    shutil.copytree(render_readme.FIGURES, figures)
    t = pd.read_csv(figures / "table2_astar_comparison.csv")
    t.loc[(t.planner == "pf") & (t.start == "A"), "cost"] = 9.876
    t.to_csv(figures / "table2_astar_comparison.csv", index=False)
    readme = tmp_path / "README.md"
    readme.write_text(render_readme.README.read_text())
    assert render_readme.main(["--check", "--readme", str(readme), "--figures", str(figures)]) == 1
    assert render_readme.main(["--readme", str(readme), "--figures", str(figures)]) == 0
    length = t.loc[(t.planner == "pf") & (t.start == "A"), "length"].iloc[0]
    assert f"9.876 ({length:.2f} m)" in readme.read_text()
    assert render_readme.main(["--check", "--readme", str(readme), "--figures", str(figures)]) == 0


def test_unknown_or_missing_blocks_are_named():
    with pytest.raises(render_readme.RenderError, match=r"markers \['nope'\] have no renderer"):
        render_readme.render(
            render_readme.README.read_text() + "<!-- table:nope -->\n<!-- /table:nope -->\n"
        )
    with pytest.raises(render_readme.RenderError, match=r"renderers \['astar', .* have no"):
        render_readme.render("no blocks here\n")


def test_missing_artefact_names_the_target(tmp_path):
    text = "<!-- table:astar -->\n<!-- /table:astar -->\n"
    only_astar = {"astar": render_readme.TABLES["astar"]}
    saved = dict(render_readme.TABLES)
    try:
        render_readme.TABLES.clear()
        render_readme.TABLES.update(only_astar)
        with pytest.raises(
            render_readme.RenderError,
            match=r"table2_astar_comparison.csv is missing; build it with `snakemake --cores 2 "
            r"figures/table2_astar_comparison.csv`",
        ):
            render_readme.render(text, tmp_path)
    finally:
        render_readme.TABLES.clear()
        render_readme.TABLES.update(saved)


def test_percentages_are_relative_to_the_reference():
    assert render_readme.pct_above(2.25383, 1.58526) == "+42 %"
    assert render_readme.pct_above(0.5, 1.0) == "-50 %"


def test_committed_planner_table_counts_every_start_and_keeps_the_curvature_bound():
    """Issue 12's targets on the committed artefact: every planner row attempted all starts
    (failures counted, not dropped) and, where the run has a curvature limit, every sampled
    path keeps it (to the metric's finite-difference resolution)."""
    t = pd.read_csv(render_readme.FIGURES / "table_dubins_planners.csv")
    assert set(t["planner"]) >= {"pfnav", "bitstar", "rrtconnect"}
    assert (t["n_starts"] == 200).all(), t[["run", "planner", "budget", "n_starts"]]
    assert (t["n_reached"] <= t["n_starts"]).all()
    limited = t[t["curvature_bound"].notna()]
    assert len(limited) > 0
    assert (limited["max_curvature"] <= limited["curvature_bound"] * (1 + 1e-3)).all()


def test_committed_scale_tables_solve_the_program_to_its_optimum():
    """The sweep's claims on the committed artefacts: every case was solved (optimal), the
    policy-iteration solution's duality gap is below 1e-7 of its objective, and where
    Clarabel solved the same program its objective agrees to 1e-5 (both solvers'
    tolerances); the closed loop never beats fast marching by more than the scoring grid's
    error (a path cheaper than the optimum would be a scoring bug)."""
    for name in ("table_scale.csv", "table_scale_large.csv"):
        t = pd.read_csv(render_readme.FIGURES / name)
        assert (t["solver_gap"].abs() <= 1e-7 * t["objective"]).all(), t[["side", "solver_gap"]]
        ref = t[t["objective_vs_reference"].notna()]
        assert (ref["objective_vs_reference"].abs() <= 1e-5).all(), ref
        assert (t["cost_ratio_fmm"] >= 0.99).all()
    small = pd.read_csv(render_readme.FIGURES / "table_scale.csv")
    assert small["objective_vs_reference"].notna().sum() >= 4  # the reference ran
