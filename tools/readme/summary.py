"""The README's one results table (experiment | paper | pfnav | page) and its run time, from
the same artefacts as the pages they link to."""

from __future__ import annotations

import json
from pathlib import Path

from pfnav.workflow.tables import markdown_table

from . import core
from .core import pct_above, read_csv, table

PAGE = "docs/results/{}.md"


def _row(name: str, what: str, paper: str, pfnav: str) -> list[str]:
    return [what, paper, pfnav, f"[{name}]({PAGE.format(name)})"]


@table("results")
def results(figures: Path) -> str:
    e1 = read_csv(figures, "table_single_integrator_summary.csv").set_index("run").loc["gamma"]
    d = read_csv(figures, "table_dubins_summary.csv").set_index("run").loc["gamma"]
    c = read_csv(figures, "table_dubins_curvature_summary.csv").set_index("run").loc["gamma"]
    a = read_csv(figures, "table2_astar_comparison.csv").set_index(["start", "planner"])["cost"]
    t1 = read_csv(figures, "table1_nsdmd_timing.csv")
    ter = read_csv(figures, "table_terrains.csv")
    be = read_csv(figures, "table_backends.csv").set_index(["experiment", "backend"])
    su = read_csv(figures, "table_suite_statistics.csv")
    su = su[su.backend == "upwind"].set_index("vehicle")
    cli = read_csv(figures, "table_suite_cli_statistics.csv").sort_values(["vehicle", "seed_set"])
    lo = read_csv(figures, "table_dubins_logged.csv").set_index("Unnamed: 0").loc["dubins_logged"]
    no = read_csv(figures, "table_noise.csv")
    sc = read_csv(figures, "table_scale_large.csv").sort_values("n_rbf")
    op = read_csv(figures, "table_dubins_planners.csv")

    def reached(r):
        return f"{r.n_reached:.0f} / {r.n_trajectories:.0f}"

    def series(col, spec=".3g"):
        return " / ".join(f"{x:{spec}}" for x in t1[col])

    grid = ter[ter.planner.str.startswith("grid optimum")].set_index("terrain").int_b_ds
    own = ter[ter.planner.str.startswith("(a)")].set_index("terrain")
    gaps = ", ".join(f"{k} {pct_above(r.int_b_ds, grid[k])}" for k, r in own.iterrows())
    big = sc[sc["map"] == "astar"].iloc[-1]
    no = no[no.noise_rise == 0]  # the constant levels
    loud = no[no.noise == no.noise.max()].set_index(["example", "law"])

    def noisy(example, law="noise_aware_budget"):
        r = loud.loc[(example, law)]
        return f"{r.collided:.0f} / {r.n:.0f} (reached {r.reached:.0f})"

    op_d = op[op.run == "dubins"].set_index(["planner", "budget"]).median_int_b_ds
    op_c = op[op.run == "dubins_curvature"].set_index(["planner", "budget"]).median_int_b_ds
    rows = [
        _row(
            "example1",
            "Example 1, single integrator (Fig. 1)",
            f"all starts reach XT1, gamma = {e1.gamma:g} active",
            f"{reached(e1)} reached, {e1.n_collided:.0f} collided; E[∫ b dt] "
            f"{e1.traversability_predicted:.3f} predicted, {e1.traversability_simulated:.3f} simulated",
        ),
        _row(
            "example2",
            "Example 2, Dubins car (Figs. 3, 4)",
            "the cars reach XT3 (A-NSDMD)",
            f"{reached(d)} reached; with curvature <= {c.curvature_bound:g}: {reached(c)} "
            f"(max {c.max_curvature:.2f}); on the upwind chain, A-NSDMD reaches "
            f"{be.loc[('dubins', 'ansdmd'), 'n_reached']:.0f} / 200",
        ),
        _row(
            "astar",
            "A* comparison (Fig. 2, Table II)",
            "P-F 6.1 vs A* 8.24 (A), 4.3 vs 9.34 (B): P-F cheaper",
            f"∫ b ds P-F {a['A', 'pf']:.3f} vs A* {a['A', 'astar_paper']:.3f} (A), "
            f"{a['B', 'pf']:.3f} vs {a['B', 'astar_paper']:.3f} (B): not supported at gamma = 10",
        ),
        _row(
            "table1",
            f"Table I, seconds at {' / '.join(str(n) for n in t1.n_rbf)} RBFs",
            f"A-NSDMD {series('paper_ansdmd_matlab_seconds', 'g')}, NSDMD "
            f"{series('paper_nsdmd_matlab_seconds', 'g')} (MATLAB)",
            f"A-NSDMD {series('ansdmd_seconds')}, NSDMD {series('nsdmd_seconds')}",
        ),
        _row(
            "terrains",
            "the authors' maps, a real DEM",
            "-",
            f"all {len(own)} reached; ∫ b ds above the grid optimum: {gaps}",
        ),
        _row(
            "robustness",
            "backends, soundness, random-scenario suite",
            "-",
            "suite (dev seeds, default backend): "
            + ", ".join(
                f"{v} {r.reached_pct:.1f} % reached, {r.collided_pct:.1f} % collided, "
                f"∫ b ds {r.median_cost_ratio:.3f} x fast marching"
                for v, r in su.iterrows()
            ),
        ),
        _row(
            "robustness",
            "`pfnav plan` with its defaults on every suite scenario",
            "-",
            "; ".join(
                f"{v}: {g.scenarios.sum():.0f} scenarios, "
                f"{(g.reached_pct * g.scenarios).sum() / g.scenarios.sum():.1f} % reached, "
                f"{g.collided.sum():.0f} collided, median ∫ b ds "
                + " / ".join(f"{x:.3f}" for x in g.median_ratio)
                + " x fast marching (dev / held-out)"
                for v, g in cli.groupby("vehicle", sort=False)
            ),
        ),
        _row(
            "logged_drives",
            "Example 2 from a drive log; process noise",
            "-",
            f"{lo['reached']:.0f} / {lo['starts']:.0f} reached from the log; at noise "
            f"s = {no.noise.max():g} the noise-aware plans with a collision-probability "
            f"budget collide {noisy('single_integrator')} (point robot) and "
            f"{noisy('dubins')} (car), "
            f"pure pursuit {noisy('single_integrator', 'pure_pursuit')} and "
            f"{noisy('dubins', 'pure_pursuit')}",
        ),
        _row(
            "scale",
            "resolution and scale",
            "625-2 592 RBFs, 5-15 min per controller",
            f"{big.n_rbf:.0f} centres in {big.seconds_total:.0f} s, ∫ b ds "
            f"{big.cost_ratio_fmm:.3f} x fast marching",
        ),
        _row(
            "ompl",
            "the Dubins car against OMPL",
            "-",
            f"`dubins` median ∫ b ds: BIT* (5 CPU s) {op_d['bitstar', 5]:.3f}, RRT-Connect "
            f"{op_d['rrtconnect', 5]:.3f}, pfnav {op_d['pfnav'].iloc[0]:.3f} (paper setting), "
            f"{op_d['pfnav_binding'].iloc[0]:.3f} (binding budget); `dubins_curvature`: "
            f"BIT* {op_c['bitstar', 5]:.3f}, pfnav {op_c['pfnav'].iloc[0]:.3f} / "
            f"{op_c['pfnav_binding'].iloc[0]:.3f}",
        ),
    ]
    return markdown_table(["experiment", "paper", "pfnav", "page"], rows)


@table("workflow_time")
def workflow_time(figures: Path) -> str:
    r = json.loads(core.WORKFLOW_RUN.read_text())
    return (
        f"Command 1 ran {r['jobs']} jobs in {r['wall_seconds'] / 60:.1f} minutes on a 2-core "
        f"machine from an empty `results/` ({r['job_seconds'] / 60:.1f} job-minutes; "
        f"[docs/performance.md](docs/performance.md#the-default-workflow)).\n"
    )
