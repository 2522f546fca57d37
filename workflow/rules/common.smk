# Rules shared by every experiment that follows the generic pipeline
# (pfnav.pipeline): snapshots -> operators -> solution -> simulation.
# {experiment} is a top-level key of config/config.yaml.

import pfnav.pipeline as pipeline


rule snapshots:
    output:
        "results/{experiment}/snapshots.npz",
    params:
        cfg=lambda wc: config[wc.experiment],
    run:
        pipeline.stage_snapshots(params.cfg, output[0], wildcards.experiment)


rule operators:
    input:
        "results/{experiment}/snapshots.npz",
    output:
        "results/{experiment}/operators.npz",
    params:
        cfg=lambda wc: config[wc.experiment],
    run:
        pipeline.stage_operators(params.cfg, input[0], output[0], wildcards.experiment)


rule solution:
    input:
        "results/{experiment}/operators.npz",
    output:
        npz="results/{experiment}/solution.npz",
        json="results/{experiment}/solution.json",
    params:
        cfg=lambda wc: config[wc.experiment],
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
        cfg=lambda wc: config[wc.experiment],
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
