"""The two environment files pin the same versions, and pyproject names every package."""

import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]


def pins_pip():
    out = {}
    for line in (ROOT / "environment" / "requirements.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, version = line.split("==")
            out[name.lower()] = version
    return out


def pins_conda():
    env = yaml.safe_load((ROOT / "environment" / "environment.yml").read_text())
    out = {}
    for dep in env["dependencies"]:
        if isinstance(dep, str) and "=" in dep and not dep.startswith("python="):
            name, version = dep.split("=", 1)
            out[name.lower()] = version
    return out


def test_pip_and_conda_pins_agree():
    assert pins_pip() == pins_conda()


def test_pyproject_declares_every_pinned_runtime_package():
    text = (ROOT / "pyproject.toml").read_text().lower()
    declared = set(re.findall(r'"([a-z0-9_.-]+)\s*[><=]', text))
    assert set(pins_pip()) <= declared | {"pytest", "pytest-benchmark", "ruff"}


def _quick_start_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    start = text.index("## Quick start")
    blocks = re.findall(r"```bash\n(.*?)```", text[start:], re.S)[:2]
    return [next(ln for ln in b.splitlines() if ln and not ln.startswith("#")) for b in blocks]


def test_ci_runs_exactly_the_readmes_test_command_and_the_reproduce_command_forces():
    """.ci/run is the README's command 2; command 1 forces every job of the default target
    (a clone's committed figures would otherwise be taken as up to date) and installs the
    same with the workflow extra instead of the test extra (plain ``-e .`` has no snakemake)."""
    reproduce, test = _quick_start_commands()
    ci = [ln for ln in (ROOT / ".ci" / "run").read_text().splitlines() if ln and ln[0] != "#"]
    assert ci[-1] == test
    assert reproduce.endswith("&& snakemake --cores 2 --forceall")
    assert reproduce.split(" && snakemake")[0] == test.split(" && python -m pytest")[0].replace(
        '-e ".[test]"', '-e ".[workflow]"'
    )


def test_the_core_install_leaves_the_workflow_stack_and_ompl_to_extras():
    """``pip install pfnav`` is the planner alone; the workflow, the OMPL baseline and the
    test suite (which runs both) are extras."""
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    names = {
        key: {re.split(r"[\[<>=;\s]", dep, maxsplit=1)[0].lower() for dep in deps}
        for key, deps in {
            "core": project["dependencies"],
            **project["optional-dependencies"],
        }.items()
    }
    extras = {"snakemake", "jupyter", "nbconvert", "nbformat", "ipykernel", "nbval", "ompl"}
    assert not names["core"] & extras
    assert {"numpy", "cvxpy", "rasterio", "pyproj", "jsonschema"} <= names["core"]
    assert extras - {"ompl"} <= names["workflow"] and names["ompl"] == {"ompl"}
    assert "pfnav[workflow,ompl]" in project["optional-dependencies"]["test"]
    assert "pfnav[test]" in project["optional-dependencies"]["dev"]
