"""pfnav installed from its wheel and used outside the checkout, without the extras.

The wheel is built from a copy of the package's sources (the checkout is not written to),
installed with ``--no-deps`` into a fresh virtual environment that sees this environment's
packages (``--system-site-packages``, and this venv's site-packages through a ``.pth``
line, which does not run its ``.pth`` files: the checkout's editable hook stays out) but
not the checkout, and run from a temporary folder. A ``sitecustomize`` on ``PYTHONPATH``
blocks the imports of the extras (workflow, notebooks, OMPL): the planner, the config and
its schema must work without them.
"""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
#: top-level modules of the extras workflow and ompl, none of which the core may import
BLOCKED = (
    "snakemake",
    "nbval",
    "jupyter",
    "jupyter_core",
    "jupyter_client",
    "nbformat",
    "nbconvert",
    "ipykernel",
    "ompl",
)
BLOCKER = f"""
import sys

BLOCKED = {set(BLOCKED)!r}


class BlockExtras:
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in BLOCKED:
            raise ImportError(f"{{name}} is blocked: pfnav's core must not import it")
        return None


sys.meta_path.insert(0, BlockExtras())
"""
#: the library outside the checkout: the default config, validated by the shipped schema, and
#: the scenario of one experiment; argv: the blocked modules
SNIPPET = """
import json, sys
import numpy as np
import pfnav
from pfnav.workflow.config_schema import SCHEMA_DIR, validate_config
from pfnav.workflow.scenario import DEFAULT_CONFIG, Scenario, load_config

try:
    import snakemake
except ImportError as err:
    blocked = str(err)
else:
    blocked = None
sc = Scenario.from_config(validate_config(load_config())["single_integrator"], "single_integrator")
print(json.dumps({
    "pfnav": pfnav.__file__, "config": str(DEFAULT_CONFIG), "schemas": str(SCHEMA_DIR),
    "blocked": blocked, "n_rbf": sc.basis.size,
    "b_target": float(sc.traversability(np.array([sc.target.centre]))[0]),
    "extras_loaded": sorted(m for m in sys.modules if m.partition(".")[0] in sys.argv[1:]),
}))
"""


def _run(cmd, **kw):
    out = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]
    return out


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """``(python, pfnav script, environment, working folder, site-packages)`` of a fresh
    venv holding pfnav's wheel."""
    import setuptools

    major, minor = (int(p) for p in setuptools.__version__.split(".")[:2])
    assert (major, minor) >= (70, 1), "the test extra's setuptools (bdist_wheel built in)"
    tmp = tmp_path_factory.mktemp("install")
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "pfnav", src / "pfnav", ignore=shutil.ignore_patterns("__pycache__"))
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input", "-q"]
    _run([*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp / "dist"), str(src)])
    (wheel,) = (tmp / "dist").glob("pfnav-*.whl")
    venv = tmp / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", "--system-site-packages", str(venv)])
    python = venv / "bin" / "python"
    site = Path(
        _run(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]
        ).stdout.strip()
    )
    ours = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")}
    (site / "_pfnav_test_deps.pth").write_text("".join(f"{p}\n" for p in sorted(ours)))
    _run([*pip, "--python", str(python), "install", "--no-deps", "--no-index", str(wheel)])
    blocker = tmp / "blocker"
    blocker.mkdir()
    (blocker / "sitecustomize.py").write_text(BLOCKER)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "PFNAV_"))}
    env.update(PYTHONPATH=str(blocker), MPLBACKEND="Agg", PYTHONNOUSERSITE="1")
    work = tmp / "elsewhere"
    work.mkdir()
    return python, venv / "bin" / "pfnav", env, work, site


def test_the_library_reads_its_config_and_schema_from_the_wheel(installed):
    python, _, env, work, site = installed
    out = _run([str(python), "-c", SNIPPET, *BLOCKED], cwd=work, env=env)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    for key in ("pfnav", "config", "schemas"):
        assert Path(got[key]).is_relative_to(site), (key, got[key])
        assert not Path(got[key]).resolve().is_relative_to(ROOT), (key, got[key])
    assert got["blocked"] and "blocked: pfnav's core must not import it" in got["blocked"]
    assert got["extras_loaded"] == []
    assert got["n_rbf"] > 0 and np.isfinite(got["b_target"])


def test_pfnav_plan_runs_from_the_wheel_without_the_extras(installed):
    _, script, env, work, _ = installed
    a = np.linspace(0, 6, 8)
    x1, x2 = np.meshgrid(a, a, indexing="ij")
    np.savetxt(work / "map.csv", (0.1 + 0.9 * np.exp(-((x1 - x2) ** 2))).T, delimiter=",")
    argv = ["plan", "--terrain", "map.csv", "--extent", "0", "6", "0", "6", "--start", "1", "5"]
    argv += ["--goal", "5", "1", "--goal-radius", "1.2", "--rbf", "8", "--samples-per-rbf", "20"]
    out = subprocess.run(
        [str(script), *argv, "--out", "run"], cwd=work, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]
    summary = json.loads((work / "run" / "summary.json").read_text())
    assert summary["reached"] and summary["solver_status"] == "optimal"
    assert "Traceback" not in out.stderr
