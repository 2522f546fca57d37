"""The workflow's one entry point: ``python -m pfnav.workflow.cli STAGE --ARG VALUE ...``.

Every rule of ``workflow/rules/*.smk`` that computes something is a ``shell:`` call of one
stage here (``workflow_cli`` in ``common.smk`` writes the command), so that a job is one
Python process that imports only the module its stage needs: a ``run:`` job would reparse
the Snakefile in a process of its own first (4-8 s a job). Each stage calls the same
function with the same arguments the rule's ``run:`` block did, so the outputs are
unchanged.

A stage is a :class:`Stage` of :data:`STAGES`: the function it calls and its arguments.
Arguments are ``--name value`` (``_`` in a name is ``-`` on the command line), of a kind:

``literal``
    a Python literal (``repr`` of the rule's params: dicts, lists, tuples, strings, numbers,
    ``None``, booleans), read back with :func:`ast.literal_eval`, so a stage gets exactly
    the objects the rule holds (tuples stay tuples, int keys stay ints);
``paths``
    one or more strings (the input files of a rule with many);
``int``, ``str`` (the default)
    one value.

``python -m pfnav.workflow.cli --list`` prints the stages (tests check that they are the
ones the rules call).
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import importlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

#: argument kind -> how its text is read (``paths``: one or more strings)
KINDS = {"literal": ast.literal_eval, "int": int, "str": str, "paths": str}


@dataclasses.dataclass(frozen=True)
class Stage:
    """``function`` (``"module:name"``) called with the arguments of ``signature``: names
    in order, each ``name`` or ``name:kind`` (a kind of :data:`KINDS`, ``str`` by
    default); those after a ``*`` are passed by keyword."""

    function: str
    signature: str

    def arguments(self) -> list[tuple[str, str, bool]]:
        """(name, kind, by keyword) of each argument."""
        out, keyword = [], False
        for item in self.signature.split():
            if item == "*":
                keyword = True
                continue
            name, _, kind = item.partition(":")
            out.append((name, kind or "str", keyword))
        return out

    def run(self, values: dict) -> None:
        module, _, name = self.function.partition(":")
        fn = getattr(importlib.import_module(module), name)
        args = self.arguments()
        fn(
            *(values[n] for n, _, kw in args if not kw),
            **{n: values[n] for n, _, kw in args if kw},
        )


def literal(obj) -> str:
    """``obj`` as a Python literal (:func:`source`), checked to read back as ``obj``: what
    a rule passes as a ``literal`` argument. A value without a literal form (a numpy scalar,
    nan, an object) raises."""
    try:
        text = source(obj)
        back = ast.literal_eval(text)
    except (ValueError, SyntaxError) as e:
        raise TypeError(f"{str(obj)[:200]} has no Python literal form") from e
    if not _same(back, obj):
        raise TypeError(f"{text[:200]} does not read back as itself")
    return text


def source(obj) -> str:
    """``repr(obj)`` but with its strings in double quotes (as JSON writes them, which
    Python reads alike), so that the shell's single quotes round it need no escapes."""
    if isinstance(obj, str):
        return json.dumps(obj)
    if isinstance(obj, dict):
        return "{" + ", ".join(f"{source(k)}: {source(v)}" for k, v in obj.items()) + "}"
    if isinstance(obj, list):
        return "[" + ", ".join(map(source, obj)) + "]"
    if isinstance(obj, tuple):
        return "(" + ", ".join(map(source, obj)) + ("," if len(obj) == 1 else "") + ")"
    if obj is None or isinstance(obj, bool | int | float):
        return repr(obj)
    raise ValueError(f"{type(obj).__name__} has no literal form here")


def _same(a, b) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


# -- what a stage does where the rule's run: block did more than call one function ----------


def run_notebook(name, sections, notebook, config):
    """Execute notebooks/<name>.ipynb on the workflow's results with the config sections it
    shows (written to ``config`` and passed in PFNAV_CONFIG; see pfnav.workflow.notebook)."""
    import yaml

    from pfnav.io import atomic_path

    with atomic_path(config, ".yaml") as tmp:
        Path(tmp).write_text(yaml.safe_dump(dict(sections), sort_keys=False))
    cwd = os.getcwd()
    # absolute paths: nbconvert runs the notebook from notebooks/
    env = {**os.environ, "PFNAV_CONFIG": f"{cwd}/{config}", "PFNAV_RESULTS": f"{cwd}/results"}
    out_dir, out_name = os.path.split(notebook)
    subprocess.run(
        [
            *("jupyter", "nbconvert", "--to", "notebook", "--execute"),
            "--ExecutePreprocessor.timeout=1800",
            f"notebooks/{name}.ipynb",
            *("--output-dir", out_dir, "--output", out_name),
        ],
        check=True,
        env=env,
    )


def run_nsdmd_example1(cfg, example, runs, out):
    """Table I's Example 1 runs, in the folder ``runs`` (a directory output)."""
    from pfnav.experiments.nsdmd_example1 import stage_example1

    os.makedirs(runs, exist_ok=True)
    stage_example1(cfg, example, runs, out)


def write_table1(table, example, csv, md, example_csv):
    """Table I without the scaling sweep (its notes: stage ``table1_nsdmd_scaling``)."""
    from pfnav.experiments.nsdmd_table import stage_table

    stage_table(table, None, example, csv, md, example_csv)


def run_suite_cli_scenario(cfg, out, vehicle, seed, extra_args):
    from pfnav.experiments.suite_cli import run_scenario

    run_scenario(cfg, out, vehicle=vehicle, seed=seed, extra_args=extra_args, log=print)


def run_replanning_world(settings, suite, out, vehicle, seed):
    from pfnav.experiments.replanning import run_world

    run_world(settings, suite, out, vehicle=vehicle, seed=seed, log=print)


def save_fig_replanning(settings, suite, point, car, out):
    """The figure of one point world and one car world (``replanning.figure.seeds``)."""
    from pfnav.experiments.replanning import save_figure

    seeds = settings["figure"]["seeds"]
    drives = {
        "point": ("single_integrator", seeds["single_integrator"], point),
        "car": ("dubins", seeds["dubins"], car),
    }
    save_figure(settings, suite, drives, out)


def run_ompl_paths(spec, npz, csv):
    """One planner job; its own process (OMPL's seed is process-wide and its Python
    callbacks hold the GIL), through the module's command line as before."""
    with tempfile.NamedTemporaryFile("w", suffix=".json") as f:
        json.dump(spec, f)
        f.flush()
        subprocess.run(
            [sys.executable, "-m", "pfnav.experiments.dubins_planners", "--spec", f.name]
            + ["--npz", npz, "--csv", csv],
            check=True,
        )


def render_pages(out):
    """Render the README's and docs/'s tables from the artefacts the run wrote
    (``tools/render_readme.py`` of the checkout the workflow runs in), then write ``out``
    (what it printed): the pages then match the figures a user just reproduced."""
    from pfnav.io import atomic_path

    done = subprocess.run(
        [sys.executable, "tools/render_readme.py"], check=True, capture_output=True, text=True
    )
    with atomic_path(out, ".txt") as tmp:
        Path(tmp).write_text(done.stdout + done.stderr)


_ME = __name__
_PIPE = "pfnav.workflow.pipeline"
_EXP = "pfnav.experiments."
_SIMULATION = "cfg:literal snapshots operators npz json trajectories metrics summary experiment"

#: stage name (the rule's, or the rules' that share it) -> what it calls
STAGES: dict[str, Stage] = {
    # the generic pipeline (common.smk); `simulation` also for dubins_logged (snapshots:
    # the drive log)
    "snapshots": Stage(f"{_PIPE}:stage_snapshots", "cfg:literal out experiment"),
    "operators": Stage(f"{_PIPE}:stage_operators", "cfg:literal snapshots out experiment"),
    "solution": Stage(f"{_PIPE}:stage_solution", "cfg:literal operators npz json experiment"),
    "simulation": Stage(f"{_PIPE}:stage_simulation", _SIMULATION),
    "table_summary": Stage(f"{_EXP}summary_table:stage_summary_table", "summary out"),
    "notebook": Stage(f"{_ME}:run_notebook", "name sections:literal notebook config"),
    "rendered_pages": Stage(f"{_ME}:render_pages", "out"),
    # the paper's examples, the A* comparison, Table I
    "fig1_single_integrator": Stage(
        "pfnav.workflow.plotting:save_fig1", "cfg:literal results_dir out"
    ),
    "fig3_dubins": Stage(f"{_EXP}dubins:save_fig3", "cfgs:literal results_dirs:literal out"),
    "fig4_dubins_controls": Stage(
        f"{_EXP}dubins:save_fig4", "cfgs:literal results_dirs:literal out"
    ),
    "astar_comparison": Stage(
        f"{_EXP}astar:stage_comparison", "cfg:literal operators npz csv json name"
    ),
    "table2_astar_comparison": Stage(f"{_EXP}astar:stage_table", "csv json out_csv out_md"),
    "fig2_astar_comparison": Stage(f"{_EXP}astar:save_fig2", "cfg:literal results_dir out"),
    "nsdmd_table_runs": Stage(f"{_EXP}nsdmd_timing:stage_table_runs", "cfg:literal out"),
    "nsdmd_scaling": Stage(f"{_EXP}nsdmd_timing:stage_scaling", "cfg:literal out"),
    "nsdmd_example1": Stage(f"{_ME}:run_nsdmd_example1", "cfg:literal example:literal runs out"),
    "table1_nsdmd_timing": Stage(f"{_ME}:write_table1", "table example csv md example_csv"),
    "table1_nsdmd_scaling": Stage(f"{_EXP}nsdmd_table:stage_scaling_notes", "table scaling md"),
    "fig_operator_scaling": Stage(f"{_EXP}nsdmd_table:save_fig_scaling", "scaling table out"),
    # terrains
    "terrain_plans": Stage(f"{_EXP}terrains:run_scenario", "cfg:literal terrain npz json"),
    "fig_terrain": Stage(f"{_EXP}terrains:save_terrain_figure", "cfg:literal terrain npz json out"),
    "table_terrains": Stage(f"{_EXP}terrains:stage_table", "plans:paths csv md"),
    # the random-scenario suite and the command line on it
    "suite_scenario": Stage(
        f"{_EXP}suite:run_scenario",
        "cfg:literal soundness:literal out * vehicle backend seed:int",
    ),
    "table_suite": Stage(f"{_EXP}suite:write_table_suite", "summaries:paths out"),
    "table_suite_statistics": Stage(f"{_EXP}suite:write_suite_statistics", "table out"),
    "fig_suite": Stage(f"{_EXP}suite:save_fig_suite", "table out"),
    "suite_cli_scenario": Stage(
        f"{_ME}:run_suite_cli_scenario", "cfg:literal out vehicle seed:int extra_args:literal"
    ),
    "table_suite_cli": Stage(f"{_EXP}suite_cli:write_table", "summaries:literal out"),
    "table_suite_cli_statistics": Stage(f"{_EXP}suite_cli:write_statistics", "table out"),
    # driving into an unknown map
    "replanning_world": Stage(
        f"{_ME}:run_replanning_world", "settings:literal suite:literal out vehicle seed:int"
    ),
    "table_replanning": Stage(f"{_EXP}replanning:write_tables", "summaries:paths drives csv md"),
    "fig_replanning": Stage(
        f"{_ME}:save_fig_replanning", "settings:literal suite:literal point car out"
    ),
    # backends, scale, logged drives, noise
    "backend_run": Stage(
        f"{_EXP}backend_comparison:run_backend", "experiment:literal entry:literal results_dir name"
    ),
    "table_backends": Stage(f"{_EXP}backend_comparison:stage_table", "runs:literal out"),
    "scale_case": Stage(
        f"{_EXP}scale:stage_case",
        "scale:literal experiments:literal map backend side:int out",
    ),
    "table_scale": Stage(f"{_EXP}scale_tables:stage_table", "cases:paths out"),
    "fig_scale": Stage(f"{_EXP}scale_tables:save_fig_scale", "table out"),
    "fig_convergence": Stage(f"{_EXP}scale_tables:save_fig_convergence", "table out"),
    "scale_refined_case": Stage(
        f"{_EXP}scale_refinement:stage_refined_case",
        "scale:literal experiments:literal map backend coarse:int fine:int out",
    ),
    "table_refinement": Stage(
        f"{_EXP}scale_refinement:stage_table_refinement", "uniform:paths refined:paths out"
    ),
    "fig_refinement": Stage(f"{_EXP}scale_refinement:save_fig_refinement", "table out"),
    "drive_log": Stage(f"{_EXP}dubins_logged:stage_drive_log", "cfg:literal out experiment"),
    "logged_operators": Stage(
        f"{_EXP}dubins_logged:stage_logged_operators",
        "cfg:literal drives operators coverage experiment",
    ),
    "table_dubins_logged": Stage(f"{_EXP}dubins_logged:save_table", "results_dirs:literal csv md"),
    "noise_sweep": Stage(
        f"{_EXP}noise:stage_noise_sweep",
        "cfgs:literal solutions:literal records:literal snapshots:literal noise:literal csv json",
    ),
    "fig_noise": Stage(f"{_EXP}noise:save_fig_noise", "sweep out"),
    "table_noise": Stage(f"{_EXP}noise:save_table", "sweep out"),
    # the Dubins car against OMPL
    "ompl_paths": Stage(f"{_ME}:run_ompl_paths", "spec:literal npz csv"),
    "table_dubins_planners": Stage(
        f"{_EXP}dubins_planners:save_table",
        "cfg:literal jobs:literal results_dirs:literal out * binding_dirs:literal",
    ),
    "fig_dubins_planners": Stage(
        f"{_EXP}dubins_planners:save_fig",
        "cfg:literal jobs:literal table results_dirs:literal out * binding_dirs:literal",
    ),
    "dubins_binding_case": Stage(f"{_EXP}dubins_binding:run_case", "sections:literal case_dir"),
    "table_dubins_convergence": Stage(
        f"{_EXP}dubins_binding:save_convergence_table", "cases:literal planners out"
    ),
    "fig_dubins_convergence": Stage(
        f"{_EXP}dubins_binding:save_fig_convergence",
        "table planners target:literal paper_centres:literal out",
    ),
}


# -- the command line --------------------------------------------------------------------------


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m pfnav.workflow.cli", description="Run one stage of the workflow."
    )
    ap.add_argument("--list", action="store_true", help="print the stages and exit")
    sub = ap.add_subparsers(dest="stage", metavar="STAGE")
    for name, st in STAGES.items():
        p = sub.add_parser(name, help=st.function)
        for arg, kind, _ in st.arguments():
            opts = {"required": True, "dest": arg}
            if kind == "paths":
                opts["nargs"] = "+"
            else:
                opts["type"] = KINDS[kind]
            p.add_argument("--" + arg.replace("_", "-"), **opts)
    return ap


def main(argv=None) -> int:
    ap = parser()
    args = vars(ap.parse_args(argv))
    if args.pop("list"):
        print("\n".join(STAGES))
        return 0
    name = args.pop("stage")
    if name is None:
        ap.error("a STAGE is required")
    STAGES[name].run(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
