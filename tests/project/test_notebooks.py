"""The notebooks are built from committed sources and only load the workflow's artefacts."""

import importlib.util
from pathlib import Path

import pytest

from pfnav.workflow.notebook import MissingArtefactError, require

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("make_notebook", ROOT / "tools" / "make_notebook.py")
make_notebook = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_notebook)
SOURCES = sorted(make_notebook.SOURCES.glob("*.py"))


def test_every_notebook_has_a_source_and_equals_its_rebuild():
    assert sorted(p.stem for p in SOURCES) == sorted(
        p.stem for p in (ROOT / "notebooks").glob("*.ipynb")
    )
    assert make_notebook.main(["--check"]) == 0, "run: python tools/make_notebook.py"


def test_a_changed_source_is_detected(tmp_path, monkeypatch):
    src = tmp_path / "src"
    src.mkdir()
    (src / "x.py").write_text("# %% [markdown]\n# Title\n\n# %%\nprint(1)\n")
    monkeypatch.setattr(make_notebook, "SOURCES", src)
    monkeypatch.setattr(make_notebook, "NOTEBOOKS", tmp_path)
    assert make_notebook.main(["--check"]) == 1
    assert make_notebook.main([]) == 0 and make_notebook.main(["--check"]) == 0
    (src / "x.py").write_text("# %% [markdown]\n# Title\n\n# %%\nprint(2)\n")
    assert make_notebook.main(["--check"]) == 1


def test_source_format():
    cells = make_notebook.parse_source(
        "# header\n# %% [markdown]\n# # T\n#\n# text\n# %%\nx = 1\n\n"
        "# %% [check]\nprint(x)\n# %% [expected]\n# 1\n"
    )
    assert cells == [("md", "# T\n\ntext"), ("code", "x = 1"), ("check", "print(x)", "1\n")]
    with pytest.raises(ValueError, match="check cell without an"):
        make_notebook.parse_source("# %% [check]\nprint(1)\n")
    with pytest.raises(ValueError, match="must follow a"):
        make_notebook.parse_source("# %%\nx = 1\n# %% [expected]\n# 1\n")


def test_require_names_the_snakemake_target(tmp_path, monkeypatch):
    monkeypatch.setenv("PFNAV_RESULTS", str(tmp_path / "results"))
    with pytest.raises(
        MissingArtefactError,
        match=r"Build them with: snakemake --cores 2 results/single_integrator/summary\.json$",
    ):
        require("single_integrator/summary.json")
    (tmp_path / "results" / "a").mkdir(parents=True)
    (tmp_path / "results" / "a" / "b.json").write_text("{}")
    assert require("a/b.json") == [tmp_path / "results" / "a" / "b.json"]


def test_results_default_to_the_workflow_folder_above_the_current_one(tmp_path, monkeypatch):
    """Without PFNAV_RESULTS a notebook opened in a checkout's notebooks/ reads the
    checkout's results/ (the nearest folder upward with a Snakefile), wherever pfnav is
    installed; without any Snakefile above, the current folder's."""
    from pfnav.workflow.notebook import results_root

    monkeypatch.delenv("PFNAV_RESULTS", raising=False)
    (tmp_path / "Snakefile").write_text("")
    (tmp_path / "notebooks").mkdir()
    monkeypatch.chdir(tmp_path / "notebooks")
    assert results_root() == tmp_path / "results"
    (tmp_path / "Snakefile").unlink()
    assert results_root() == tmp_path / "notebooks" / "results"


@pytest.mark.parametrize("source", SOURCES, ids=[p.stem for p in SOURCES])
def test_notebook_stops_on_a_missing_artefact_naming_its_target(source, tmp_path, monkeypatch):
    """The first code cell of every notebook, with an empty results folder, stops before
    computing anything, naming the snakemake target to build."""
    monkeypatch.setenv("PFNAV_RESULTS", str(tmp_path / "results"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    first = next(c for c in make_notebook.parse_source(source.read_text()) if c[0] == "code")
    with pytest.raises(MissingArtefactError, match=r"snakemake --cores 2 (results|figures)/\S+"):
        exec(compile(first[1], str(source), "exec"), {})
    assert not (tmp_path / "results").exists()  # nothing was computed or written
