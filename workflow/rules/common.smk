# Rules shared by every experiment that follows the generic pipeline
# (pfnav.pipeline): snapshots -> operators -> solution -> simulation.
# {experiment} is a top-level key of config/config.yaml whose section has `program` and
# `simulation` (PIPELINE_EXPERIMENTS). Each rule's params hold only the config keys its
# stage reads (workflow_names.STAGE_KEYS), so that Snakemake reruns a stage exactly when one of
# them changes. An experiment with `scene_from: other` takes other's snapshots and
# operators (the config check requires its scene keys to be equal).

import importlib.util
import sys
from pathlib import Path

import pfnav.workflow_names as names


def lazy_module(name):
    """The module ``name``, executed at its first attribute access. Every job reparses this
    workflow in its own process: each should import only what its own rule runs (the
    plotting, solver and planner stacks cost seconds a process)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    spec.loader = importlib.util.LazyLoader(spec.loader)
    loaded = importlib.util.module_from_spec(spec)
    sys.modules[name] = loaded
    spec.loader.exec_module(loaded)
    return loaded


summary_table = lazy_module("pfnav.experiments.summary_table")
pipeline = lazy_module("pfnav.pipeline")

PIPELINE_EXPERIMENTS = [
    k for k, v in config.items() if isinstance(v, dict) and {"program", "simulation"} <= set(v)
]


wildcard_constraints:
    experiment="|".join(PIPELINE_EXPERIMENTS),


def res(name):
    """Resources of a class of jobs (config key `resources`), for `resources: **res(...)`."""
    return config["resources"][name]


def scene_of(experiment):
    """The experiment whose snapshots and operators `experiment` uses."""
    return config[experiment].get("scene_from") or experiment


def heavy_if(*names):
    """Resources for a rule whose job is heavy for the experiments named, a stage otherwise."""
    return {
        key: (lambda wc, key=key: res("heavy" if wc.experiment in names else "stage")[key])
        for key in ("mem_mb", "runtime")
    }


rule snapshots:
    output:
        "results/{experiment}/snapshots.npz",
    params:
        cfg=lambda wc: names.stage_config(config[wc.experiment], "snapshots"),
    resources:
        **res("stage"),
    run:
        pipeline.stage_snapshots(params.cfg, output[0], wildcards.experiment)


rule operators:
    input:
        "results/{experiment}/snapshots.npz",
    output:
        "results/{experiment}/operators.npz",
    params:
        cfg=lambda wc: names.stage_config(config[wc.experiment], "operators"),
    resources:
        **res("stage"),
    run:
        pipeline.stage_operators(params.cfg, input[0], output[0], wildcards.experiment)


rule solution:
    input:
        lambda wc: f"results/{scene_of(wc.experiment)}/operators.npz",
    output:
        npz="results/{experiment}/solution.npz",
        json="results/{experiment}/solution.json",
    params:
        cfg=lambda wc: names.stage_config(config[wc.experiment], "solution"),
    resources:
        **heavy_if("dubins", "dubins_curvature"),
    run:
        pipeline.stage_solution(
            params.cfg, input[0], output.npz, output.json, wildcards.experiment
        )


rule simulation:
    input:
        snapshots=lambda wc: f"results/{scene_of(wc.experiment)}/snapshots.npz",
        operators=lambda wc: f"results/{scene_of(wc.experiment)}/operators.npz",
        npz="results/{experiment}/solution.npz",
        json="results/{experiment}/solution.json",
    output:
        trajectories="results/{experiment}/trajectories.npz",
        metrics="results/{experiment}/metrics.csv",
        summary="results/{experiment}/summary.json",
    params:
        cfg=lambda wc: names.stage_config(config[wc.experiment], "simulation"),
    resources:
        **res("stage"),
    run:
        pipeline.stage_simulation(
            params.cfg,
            input.snapshots,
            input.operators,
            input.npz,
            input.json,
            output.trajectories,
            output.metrics,
            output.summary,
            wildcards.experiment,
        )


rule table_summary:
    input:
        "results/{experiment}/summary.json",
    output:
        report(
            "figures/table_{experiment}_summary.csv",
            caption="../report/table_summary.rst",
            category="Summaries",
        ),
    resources:
        **res("light"),
    run:
        summary_table.stage_summary_table(input[0], output[0])


def execute_notebook(name, sections, out_notebook, out_config):
    """Execute notebooks/<name>.ipynb on the workflow's results with the config sections it
    shows (written to out_config and passed in PFNAV_CONFIG; see pfnav.notebook)."""
    import yaml

    from pfnav.io import atomic_path

    with atomic_path(out_config, ".yaml") as tmp:
        Path(tmp).write_text(yaml.safe_dump(dict(sections), sort_keys=False))
    shell(
        # absolute paths: nbconvert runs the notebook from notebooks/
        f"PFNAV_CONFIG=$(pwd)/{out_config} PFNAV_RESULTS=$(pwd)/results jupyter nbconvert --to notebook "
        f"--execute --ExecutePreprocessor.timeout=1800 notebooks/{name}.ipynb "
        f"--output-dir results/notebooks --output {name}.ipynb"
    )
