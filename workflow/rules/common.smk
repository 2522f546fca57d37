# Rules shared by every experiment that follows the generic pipeline
# (pfnav.workflow.pipeline): snapshots -> operators -> solution -> simulation.
# {experiment} is a top-level key of config/config.yaml whose section has `program` and
# `simulation` (PIPELINE_EXPERIMENTS). Each rule's params hold only the config keys its
# stage reads (workflow_names.STAGE_KEYS), so that Snakemake reruns a stage exactly when one of
# them changes. An experiment with `scene_from: other` takes other's snapshots and
# operators (the config check requires its scene keys to be equal).
#
# Every rule that computes something is a `shell:` call of one stage of pfnav.workflow.cli
# (workflow_cli() below), its output and errors in its `log:` (logfile() below, logs/):
# a job is then one Python process that imports what its stage needs, where a `run:` job
# would reparse this workflow in a process of its own first (4-8 s a job). Params that a
# stage takes as a whole are passed as Python literals (pfnav.workflow.cli.literal).

import importlib.util
import os
import shlex
import sys

import pfnav.workflow.names as names
from pfnav.workflow.cli import literal

# `python` in a job is the interpreter running Snakemake, as a `run:` block's was (also when
# snakemake is called by its path in a virtual environment that is not activated); the
# default prefix's strict mode kept
shell.prefix(
    "set -euo pipefail; export PATH=%s:\"$PATH\"; " % shlex.quote(os.path.dirname(sys.executable))
)

#: the namespaces of a job a shell command can name (Snakemake's format fields)
JOB_FIELDS = ("input", "output", "params", "wildcards", "threads", "resources", "log")


def logfile(rule, *wildcards):
    """The log of a rule: logs/<rule>.log, or logs/<rule>/<wildcard>/.../<wildcard>.log
    for a rule whose output has wildcards (one log a job)."""
    if not wildcards:
        return f"logs/{rule}.log"
    return f"logs/{rule}/" + "/".join("{%s}" % w for w in wildcards) + ".log"


def workflow_cli(stage, **args):
    """The shell command of a rule that runs `stage` of pfnav.workflow.cli: each keyword is
    an argument of the stage, its value a field of the job ("output.npz", "params.cfg",
    "wildcards.experiment", "input": quoted by Snakemake), a string with wildcards in it
    ("results/backends/{wildcards.experiment}": wildcards are names, no quotes) or a
    literal string; stdout and stderr go to the rule's log."""
    parts = ["python -m pfnav.workflow.cli", stage]
    for name, value in args.items():
        if value.split(".")[0].split("[")[0] in JOB_FIELDS:
            text = "{%s:q}" % value
        elif "{" in value:
            if "'" in value:
                raise ValueError(f"{stage} --{name}: {value!r}; expected no quotes")
            text = f"'{value}'"
        else:
            text = shlex.quote(value)
        parts.append(f"--{name.replace('_', '-')} {text}")
    return " ".join(parts) + " > {log:q} 2>&1"


def lazy_module(name):
    """The module ``name``, executed at its first attribute access: the main process
    imports only the modules whose functions some params call (a scenario's config, a
    scale case's map sources), and only when a job needs them."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    spec.loader = importlib.util.LazyLoader(spec.loader)
    loaded = importlib.util.module_from_spec(spec)
    sys.modules[name] = loaded
    spec.loader.exec_module(loaded)
    return loaded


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


def simulation_cli(experiment):
    """The shell command of a closed-loop rule (`simulation`, `logged_simulation`), whose
    inputs are named snapshots (or the drive log: drives), operators, npz, json."""
    return workflow_cli(
        "simulation",
        cfg="params.cfg",
        snapshots="input[0]",
        operators="input[1]",
        npz="input.npz",
        json="input.json",
        trajectories="output.trajectories",
        metrics="output.metrics",
        summary="output.summary",
        experiment=experiment,
    )


rule snapshots:
    output:
        "results/{experiment}/snapshots.npz",
    params:
        cfg=lambda wc: literal(names.stage_config(config[wc.experiment], "snapshots")),
    log:
        logfile("snapshots", "experiment"),
    resources:
        **res("stage"),
    shell:
        workflow_cli(
            "snapshots", cfg="params.cfg", out="output[0]", experiment="wildcards.experiment"
        )


rule operators:
    input:
        "results/{experiment}/snapshots.npz",
    output:
        "results/{experiment}/operators.npz",
    params:
        cfg=lambda wc: literal(names.stage_config(config[wc.experiment], "operators")),
    log:
        logfile("operators", "experiment"),
    resources:
        **res("stage"),
    shell:
        workflow_cli(
            "operators",
            cfg="params.cfg",
            snapshots="input[0]",
            out="output[0]",
            experiment="wildcards.experiment",
        )


rule solution:
    input:
        lambda wc: f"results/{scene_of(wc.experiment)}/operators.npz",
    output:
        npz="results/{experiment}/solution.npz",
        json="results/{experiment}/solution.json",
    params:
        cfg=lambda wc: literal(names.stage_config(config[wc.experiment], "solution")),
    log:
        logfile("solution", "experiment"),
    resources:
        **heavy_if("dubins", "dubins_curvature"),
    shell:
        workflow_cli(
            "solution",
            cfg="params.cfg",
            operators="input[0]",
            npz="output.npz",
            json="output.json",
            experiment="wildcards.experiment",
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
        cfg=lambda wc: literal(names.stage_config(config[wc.experiment], "simulation")),
    log:
        logfile("simulation", "experiment"),
    resources:
        **res("stage"),
    shell:
        simulation_cli("wildcards.experiment")


rule table_summary:
    input:
        "results/{experiment}/summary.json",
    output:
        report(
            "figures/table_{experiment}_summary.csv",
            caption="../report/table_summary.rst",
            category="Summaries",
        ),
    log:
        logfile("table_summary", "experiment"),
    resources:
        **res("light"),
    shell:
        workflow_cli("table_summary", summary="input[0]", out="output[0]")


def notebook_cli(name):
    """The shell command of a notebook rule: execute notebooks/<name>.ipynb on the workflow's
    results with the config sections it shows (params.sections, written to output.config
    and passed in PFNAV_CONFIG; see pfnav.workflow.notebook)."""
    return workflow_cli(
        "notebook",
        name=name,
        sections="params.sections",
        notebook="output.notebook",
        config="output.config",
    )
