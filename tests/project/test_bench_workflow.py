"""benchmarks/bench_workflow.py: seconds per job read from a Snakemake log."""

import importlib.util
from pathlib import Path

import pytest

from pfnav.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location(
    "bench_workflow", ROOT / "benchmarks" / "bench_workflow.py"
)
bench_workflow = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench_workflow)

# two jobs on two cores (the second starts before the first ends), then a third
LOG = """Building DAG of jobs...
Execute 2 jobs...
[Wed Dec 16 15:40:39 2026]
localrule scale_case:
    output: results/scale/astar_upwind_100.json
    jobid: 86
    reason: Forced execution
    wildcards: map=astar, backend=upwind, side=100
[Wed Dec 16 15:40:40 2026]
localrule table_backends:
    output: figures/table_backends.csv
    jobid: 45
[Wed Dec 16 15:41:09 2026]
Finished jobid: 45 (Rule: table_backends)
1 of 3 steps (33%) done
[Wed Dec 16 15:42:03 2026]
Finished jobid: 86 (Rule: scale_case)
[Wed Dec 16 15:42:03 2026]
rule all:
    jobid: 0
[Wed Dec 16 15:42:05 2026]
Finished jobid: 0 (Rule: all)
"""


def test_job_seconds_and_the_wall_clock_of_overlapping_jobs():
    t = bench_workflow.job_times(LOG).set_index("jobid")
    assert t.loc[86, "seconds"] == 84 and t.loc[86, "wildcards"].startswith("map=astar")
    assert t.loc[45, "seconds"] == 29 and t.loc[45, "wildcards"] == ""
    assert t.loc[0, "rule"] == "all" and t.loc[0, "seconds"] == 2
    s = bench_workflow.summary(t.reset_index(), "x.log")
    assert s["jobs"] == 3 and s["wall_seconds"] == 86 and s["job_seconds"] == 115
    assert list(s["per_rule"]) == ["scale_case", "table_backends", "all"]
    assert s["longest"][0]["rule"] == "scale_case"


def test_a_log_without_a_finished_job_is_refused():
    with pytest.raises(InputError, match="no finished job"):
        bench_workflow.job_times("Building DAG of jobs...\n")
