# Rules shared by every experiment that follows the generic pipeline
# (pfnav.pipeline): snapshots -> operators -> solution -> simulation.
# {experiment} is a top-level key of config/config.yaml. Each rule's params hold only the
# config keys its stage reads (pipeline.STAGE_KEYS), so that Snakemake reruns a stage
# exactly when one of them changes.

import pfnav.pipeline as pipeline


rule snapshots:
    output:
        "results/{experiment}/snapshots.npz",
    params:
        cfg=lambda wc: pipeline.stage_config(config[wc.experiment], "snapshots"),
    run:
        pipeline.stage_snapshots(params.cfg, output[0], wildcards.experiment)


rule operators:
    input:
        "results/{experiment}/snapshots.npz",
    output:
        "results/{experiment}/operators.npz",
    params:
        cfg=lambda wc: pipeline.stage_config(config[wc.experiment], "operators"),
    run:
        pipeline.stage_operators(params.cfg, input[0], output[0], wildcards.experiment)


rule solution:
    input:
        "results/{experiment}/operators.npz",
    output:
        npz="results/{experiment}/solution.npz",
        json="results/{experiment}/solution.json",
    params:
        cfg=lambda wc: pipeline.stage_config(config[wc.experiment], "solution"),
    run:
        pipeline.stage_solution(
            params.cfg, input[0], output.npz, output.json, wildcards.experiment
        )


rule simulation:
    input:
        snapshots="results/{experiment}/snapshots.npz",
        operators="results/{experiment}/operators.npz",
        npz="results/{experiment}/solution.npz",
        json="results/{experiment}/solution.json",
    output:
        trajectories="results/{experiment}/trajectories.npz",
        metrics="results/{experiment}/metrics.csv",
        summary="results/{experiment}/summary.json",
    params:
        cfg=lambda wc: pipeline.stage_config(config[wc.experiment], "simulation"),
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


def executed_notebook(name):
    """Shell command that executes notebooks/<name>.ipynb against the workflow's results."""
    return (
        f"PFNAV_RESULTS=$(pwd)/results jupyter nbconvert --to notebook --execute "
        f"--ExecutePreprocessor.timeout=1800 notebooks/{name}.ipynb "
        f"--output-dir results/notebooks --output {name}.ipynb"
    )
