"""The cluster profiles: the local stand-in runs every job as its own process through the
cluster-generic executor and builds real targets; the slurm profile maps the resources."""

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("root_conftest", ROOT / "conftest.py")
root_conftest = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(root_conftest)


def test_slurm_profile_uses_the_slurm_executor_and_every_rule_has_resources():
    prof = yaml.safe_load((ROOT / "profiles" / "slurm" / "config.yaml").read_text())
    assert prof["executor"] == "slurm"
    classes = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["resources"]
    for smk in (ROOT / "workflow" / "rules").glob("*.smk"):
        lines = smk.read_text().splitlines()
        n_rules = sum(ln.startswith("rule ") for ln in lines)
        used = sum(re.match(r"^\s+\*\*(res|heavy_if)\(", ln) is not None for ln in lines)
        assert used == n_rules, f"{smk.name}: {used} of {n_rules} rules declare resources"
    assert all({"mem_mb", "runtime"} <= set(c) for c in classes.values())


@pytest.mark.slow
def test_local_cluster_profile_builds_targets_as_separate_jobs(tmp_path):
    for name in ("data", "notebooks"):
        (tmp_path / name).symlink_to(ROOT / name)
    (tmp_path / "config").mkdir()
    (tmp_path / "config" / "config.yaml").write_text(yaml.safe_dump(root_conftest.small_config()))
    (tmp_path / "profiles").symlink_to(ROOT / "profiles")
    targets = ["results/single_integrator/snapshots.npz", "results/single_integrator/operators.npz"]
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "snakemake",
            "--snakefile",
            str(ROOT / "Snakefile"),
            "--profile",
            "profiles/local-cluster",
            "--directory",
            str(tmp_path),
            *targets,
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]
    logs = sorted((tmp_path / ".snakemake" / "local-cluster").glob("*.log"))
    assert len(logs) == 2  # one submitted process per job
    assert all("mem_mb=2000 runtime=15min threads=1" in p.read_text() for p in logs)
    with np.load(tmp_path / targets[1]) as f:
        assert f["pf"].shape == (3, 625, 625)
