"""The two environment files pin the same versions, and pyproject names every package."""

import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent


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
