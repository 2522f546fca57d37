"""The Snakemake workflow itself: it plans every target, and stops on a bad config before
any job (subprocess runs of snakemake; slow: each parses the workflow)."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def workdir(tmp_path) -> Path:
    """An empty working directory with the repository's inputs (config, data, notebooks)."""
    for name in ("config", "data", "notebooks"):
        (tmp_path / name).symlink_to(ROOT / name)
    return tmp_path


def snakemake(*args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=900,
    )


def job_counts(text: str) -> dict[str, int]:
    """Jobs per rule from a dry run's job stats."""
    counts = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[1].isdigit():
            counts[parts[0]] = int(parts[1])
    return counts


def test_dry_run_plans_every_target(tmp_path):
    """In an empty working directory the dry run plans the default target `all`: every rule
    that writes a figure or a table of the paper or of the light extensions, the Dubins
    scene once (shared by dubins_curvature), and none of the heavy sweeps. The command is
    ``snakemake -n`` as a user types it, without --cores."""
    wd = workdir(tmp_path)
    out = snakemake("-n", "--directory", str(wd), cwd=wd)
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]
    counts = job_counts(out.stdout + out.stderr)
    for rule in (
        "fig1_single_integrator",
        "fig3_dubins",
        "fig4_dubins_controls",
        "fig2_astar_comparison",
        "table2_astar_comparison",
        "table1_nsdmd_timing",
        "nsdmd_table_runs",
        "table_terrains",
        "notebook_dubins",
        "notebook_nsdmd_timing",
        "table_backends",
        "noise_sweep",
        "table_dubins_logged",
    ):
        assert counts.get(rule) == 1, rule
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    assert counts["fig_terrain"] == len(cfg["terrains"])
    # snapshots/operators: single_integrator, astar, dubins (dubins_curvature reuses dubins')
    assert counts["snapshots"] == counts["operators"] == 3
    # solution: single_integrator, dubins, dubins_curvature, dubins_logged (astar has its
    # own); simulation: the first three (dubins_logged has its own, reading the drive log)
    assert counts["solution"] == 4 and counts["simulation"] == 3
    # the backend comparison without the pairs only backends_full runs
    bc = cfg["backend_comparison"]
    full_only = sum(len(v) for v in bc["full_only"].values())
    assert full_only > 0
    assert counts["backend_run"] == len(bc["experiments"]) * len(bc["backends"]) - full_only
    # the heavy sweeps are their own targets
    for rule in ("nsdmd_scaling", "fig_operator_scaling", "suite_scenario", "scale_case"):
        assert rule not in counts, rule


def test_paper_target_plans_the_papers_figures_and_tables_only(tmp_path):
    """`paper`: Examples 1 and 2, the A* comparison, Table I at the paper's sizes and their
    notebooks; `table1_scaling` and `backends_full` plan the sweeps left out of `all`."""
    wd = workdir(tmp_path)
    out = snakemake("-n", "--directory", str(wd), "paper", cwd=wd)
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]
    counts = job_counts(out.stdout + out.stderr)
    notebooks = {r for r in counts if r.startswith("notebook_")}
    assert notebooks == {
        "notebook_single_integrator",
        "notebook_dubins",
        "notebook_astar_comparison",
        "notebook_nsdmd_timing",
    }
    assert counts["table1_nsdmd_timing"] == counts["fig2_astar_comparison"] == 1
    assert counts["snapshots"] == 3 and counts["solution"] == 3
    for rule in ("backend_run", "terrain_plans", "nsdmd_scaling", "noise_sweep", "drive_log"):
        assert rule not in counts, rule
    out = snakemake("-n", "--directory", str(wd), "table1_scaling", "backends_full", cwd=wd)
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]
    counts = job_counts(out.stdout + out.stderr)
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    bc = cfg["backend_comparison"]
    assert counts["backend_run"] == len(bc["experiments"]) * len(bc["backends"])
    assert counts["nsdmd_scaling"] == counts["table1_nsdmd_scaling"] == 1
    assert counts["fig_operator_scaling"] == 1


#: every target: together they hold every rule
EVERY_TARGET = (
    "all",
    "paper",
    "table1_scaling",
    "backends_full",
    "robustness",
    "scale",
    "suite_quick",
    "suite",
    "suite_heldout",
    "suite_cli",
    "dubins_planners",
    "replanning",
    "replanning_quick",
    "figures/fig_scale_large.png",
    "figures/fig_convergence_large.png",
    "figures/fig_refinement_large.png",
)


def test_every_rule_logs_and_calls_a_stage_of_the_entry_point(tmp_path):
    """Every rule that runs a job has a log and is a shell call of one stage of
    ``python -m pfnav.workflow.cli``, the stages the rules call are the entry point's
    stages, and the entry point parses every job's arguments (the dry run of every target
    with its shell commands, ``-p``)."""
    import shlex

    from pfnav.workflow.cli import STAGES, parser

    wd = workdir(tmp_path)
    out = snakemake("-n", "-p", "--forceall", "--directory", str(wd), *EVERY_TARGET, cwd=wd)
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]
    jobs, job = [], None
    for line in out.stdout.splitlines():
        if line.startswith(("rule ", "localrule ")):
            job = {"rule": line.split()[1].rstrip(":")}
            jobs.append(job)
        elif job is not None and line.startswith(("    output:", "    log:")):
            job[line.split(":")[0].strip()] = line.split(":", 1)[1].strip()
        elif job is not None and line.startswith("Shell command:"):
            job["shell"] = line.split(":", 1)[1].strip()
    listed = snakemake("--list-rules", "--directory", str(wd), cwd=wd)
    rules = {ln.strip() for ln in listed.stdout.splitlines() if ln.strip()}
    assert {j["rule"] for j in jobs} == rules, "a rule is in no target"
    called = set()
    for j in (j for j in jobs if "output" in j):
        assert j.get("log", "").startswith(f"logs/{j['rule']}"), j
        cmd = shlex.split(j.get("shell", ""))
        assert cmd[:3] == ["python", "-m", "pfnav.workflow.cli"], j
        assert cmd[-3:] == [">", j["log"], "2>&1"], j
        parser().parse_args(cmd[3:-3])  # every literal reads back, every argument is known
        called.add(cmd[3])
    assert called == set(STAGES)


def test_unlock_after_a_killed_run_needs_no_cores(tmp_path):
    """A run killed mid-way leaves its locks (.snakemake/locks/, Snakemake's file
    persistence); the next run refuses to start, and ``snakemake --unlock`` (no --cores:
    the timing rules' threads do not ask for them when no job runs) removes them."""
    wd = workdir(tmp_path)
    target = "results/single_integrator/snapshots.npz"
    locks = wd / ".snakemake" / "locks"
    locks.mkdir(parents=True)
    (locks / "0.output.lock").write_text(target + "\n")
    run = snakemake("--cores", "1", "--directory", str(wd), target, cwd=wd)
    assert run.returncode != 0 and "Directory cannot be locked" in run.stdout + run.stderr
    out = snakemake("--unlock", "--directory", str(wd), cwd=wd)
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]
    assert "Unlocked working directory" in out.stdout + out.stderr
    assert not list(locks.glob("*.lock")) and not (wd / "results").exists()


def test_bad_config_stops_before_any_job(tmp_path):
    (tmp_path / "wd").mkdir()
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "single_integrator:\n  data: {n_sample: 5}\nterrains:\n  dem: {paper: {n_rbf: 2}}\n"
    )
    wd = workdir(tmp_path / "wd")
    out = snakemake("-n", "--cores", "1", "--configfile", str(bad), "--directory", str(wd), cwd=wd)
    text = out.stdout + out.stderr  # snakemake reports errors on either
    assert out.returncode != 0
    assert "config key single_integrator.data.n_sample: unknown key" in text
    assert "config key terrains.dem.paper.n_rbf: got 2; expected a number >= 4" in text
    assert "Building DAG" not in text and not (wd / "results").exists()


def test_report_holds_the_figure_tables_with_captions(tmp_path):
    """`snakemake --report` after a small run: the report lists the reported outputs, each
    with its caption (workflow/report/*.rst). The report command has no --cores, as a user
    types it (it runs no job)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("root_conftest", ROOT / "conftest.py")
    root_conftest = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(root_conftest)
    wd = tmp_path / "wd"
    wd.mkdir()
    for name in ("data", "notebooks"):
        (wd / name).symlink_to(ROOT / name)
    (wd / "config").mkdir()
    (wd / "config" / "config.yaml").write_text(yaml.safe_dump(root_conftest.small_config()))
    target = "figures/table_single_integrator_summary.csv"
    run = snakemake("--cores", "2", "--directory", str(wd), target, cwd=wd)
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    rep = snakemake("--directory", str(wd), "--report", str(wd / "report.zip"), target, cwd=wd)
    assert rep.returncode == 0, (rep.stdout + rep.stderr)[-3000:]
    import zipfile

    with zipfile.ZipFile(wd / "report.zip") as z:
        names = z.namelist()
        text = "".join(
            z.read(n).decode("utf-8", "replace") for n in names if n.endswith((".html", ".js"))
        )
    assert any(n.endswith("table_single_integrator_summary.csv") for n in names)
    assert "Summary of pipeline experiment" in text


def test_bad_nested_key_of_a_newer_section_stops_the_dry_run(tmp_path):
    (tmp_path / "wd").mkdir()
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "suite:\n  world:\n    terrain: {n_hill: [4, 8]}\n"
        "noise:\n  examples:\n    dubins:\n      follower: {lookahead: -0.7}\n"
    )
    wd = workdir(tmp_path / "wd")
    out = snakemake("-n", "--cores", "1", "--configfile", str(bad), "--directory", str(wd), cwd=wd)
    text = out.stdout + out.stderr
    assert out.returncode != 0
    assert "config key suite.world.terrain.n_hill: unknown key" in text
    assert (
        "config key noise.examples.dubins.follower.lookahead: got -0.7; expected a number > 0"
        in text
    )
    assert "Building DAG" not in text and not (wd / "results").exists()


def test_markdown_table_writes_one_pipe_table_and_refuses_a_ragged_row():
    from pfnav.workflow.tables import markdown_table, table_lines

    assert markdown_table(["", "a"], [["x", 1.5], ["y", "p\\|q"]]) == (
        "|  | a |\n|---|---|\n| x | 1.5 |\n| y | p\\|q |\n"
    )
    assert table_lines(("a", "b"), []) == ["| a | b |", "|---|---|"]
    with pytest.raises(ValueError, match="has 1 cells; expected 2"):
        markdown_table(["a", "b"], [["only one"]])
