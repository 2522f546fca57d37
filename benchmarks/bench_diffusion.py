"""The diffusion learned back per centre from noisy drive logs against the true s(x)^2 / 2.

Usage: ``python benchmarks/bench_diffusion.py [--n-transitions 100000 300000 1000000]
[--bandwidth 0.5] [--json out.json]``

Runs :func:`pfnav.experiments.diffusion_accuracy.accuracy_table` on the config's
``diffusion_accuracy`` section (the ``dubins_logged`` scene at full size: 18 x 18 x 8
centres, random-policy drives of the Dubins car; cases: constant ``s = 0.1`` and terrain
``s = 0.05 + 0.15 r(x)``) and prints the table of docs/benchmarks.md. Target (issue 22):
median relative error over the interior centres within 10 %.
"""

from __future__ import annotations

import argparse
import json
import os

from pfnav.experiments.diffusion_accuracy import accuracy_table, markdown
from pfnav.experiments.nsdmd_timing import machine
from pfnav.workflow.scenario import load_config, merge

TARGET = 0.10


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-transitions", type=int, nargs="*", default=None)
    parser.add_argument("--bandwidth", type=float, default=None)
    parser.add_argument("--json", default=None, help="also write the rows here")
    args = parser.parse_args(argv)
    cfg = load_config()
    sec = cfg["diffusion_accuracy"]
    if args.n_transitions:
        sec = merge(sec, {"n_transitions": args.n_transitions})
    if args.bandwidth is not None:
        sec = merge(sec, {"bandwidth": args.bandwidth})
    m = machine()
    print(f"{m['cpu']}, {m['cores']} cores; load average before: {os.getloadavg()[0]:.2f}")
    table = accuracy_table(cfg, sec)
    print(markdown(table))
    for _, r in table.iterrows():
        verdict = "met" if r["median_rel_error"] <= TARGET else "not met"
        print(f"{r['case']} {r['n_transitions']}: {100 * r['median_rel_error']:.1f} % ({verdict})")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"section": sec, "rows": table.to_dict(orient="records")}, f, indent=1)


if __name__ == "__main__":
    main()
