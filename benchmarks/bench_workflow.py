"""Seconds per job of a Snakemake run, read from its log: what the default workflow costs.

Usage::

    git clone <repo> fresh && cd fresh   # an empty results/
    <the README's reproduce command>     # snakemake --cores 2
    python benchmarks/bench_workflow.py .snakemake/log/<the run>.snakemake.log \\
        --out docs/workflow_run.csv --summary docs/workflow_run.json

Each job's seconds run from the log line that starts it to the one that reports it
finished (with ``--cores 2`` two jobs overlap, so their sum is about twice the wall clock).
The summary holds the run's wall clock (first job start to last job end), the number of
jobs, the sum of job seconds, and the sums per rule, largest first. The README's statement
of the default workflow's duration is checked against the summary by tests/project/test_readme.py.
"""

from __future__ import annotations

import argparse
import datetime
import re
from pathlib import Path

import pandas as pd

from pfnav.errors import InputError
from pfnav.io import write_json_atomic

STAMP = re.compile(r"\[(\w{3} \w{3} +\d+ [\d:]+ \d{4})\]")
START = re.compile(r"(?:local)?rule (\w+):")
JOBID = re.compile(r"\s+jobid: (\d+)")
WILDCARDS = re.compile(r"\s+wildcards: (.*)")
FINISHED = re.compile(r"Finished jobid: (\d+)")


def job_times(log_text: str) -> pd.DataFrame:
    """One row per finished job: ``jobid, rule, wildcards, start, seconds``."""
    stamp = current = started = None
    jobs: dict[str, dict] = {}
    rows = []
    last = None
    for line in log_text.splitlines():
        if m := STAMP.match(line):
            stamp = datetime.datetime.strptime(m.group(1), "%a %b %d %H:%M:%S %Y")
        elif m := START.match(line):
            current, started = m.group(1), stamp
        elif (m := JOBID.match(line)) and current is not None:
            last = m.group(1)
            jobs[last] = {"jobid": int(last), "rule": current, "wildcards": "", "start": started}
            current = None
        elif (m := WILDCARDS.match(line)) and last is not None:
            jobs[last]["wildcards"] = m.group(1)
        elif m := FINISHED.match(line):
            job = jobs[m.group(1)]
            rows.append({**job, "end": stamp, "seconds": (stamp - job["start"]).total_seconds()})
    if not rows:
        raise InputError("no finished job in the log; expected a Snakemake run's log")
    return pd.DataFrame(rows)


def summary(table: pd.DataFrame, log_name: str) -> dict:
    per_rule = (
        table.groupby("rule")["seconds"].agg(["count", "sum"]).sort_values("sum", ascending=False)
    )
    return {
        "log": log_name,
        "jobs": int(len(table)),
        "wall_seconds": float((table["end"].max() - table["start"].min()).total_seconds()),
        "job_seconds": float(table["seconds"].sum()),
        "per_rule": {
            r: {"jobs": int(row["count"]), "seconds": float(row["sum"])}
            for r, row in per_rule.iterrows()
        },
        "longest": table.nlargest(10, "seconds")[["rule", "wildcards", "seconds"]].to_dict(
            "records"
        ),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log", help="a .snakemake/log/*.snakemake.log of the run")
    ap.add_argument("--out", help="CSV of the jobs")
    ap.add_argument("--summary", help="JSON summary")
    args = ap.parse_args(argv)
    table = job_times(Path(args.log).read_text())
    record = summary(table, Path(args.log).name)
    if args.out:
        table.drop(columns=["start", "end"]).to_csv(args.out, index=False)
    if args.summary:
        write_json_atomic(args.summary, record)
    print(
        f"{record['jobs']} jobs, {record['wall_seconds'] / 60:.1f} min wall, "
        f"{record['job_seconds'] / 60:.1f} job-minutes"
    )
    for r, v in list(record["per_rule"].items())[:12]:
        print(f"  {r:28s} {v['jobs']:3d} jobs {v['seconds']:8.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
