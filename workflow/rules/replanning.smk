# Driving into an unknown map (issue 24): the suite's worlds (suite.world) driven with a
# sensor radius and a plan every T seconds, against fast marching from scratch and the
# full-knowledge plan (pfnav.planning.drive, pfnav.experiments.replanning).
#
#   snakemake --cores 2 replanning        figures/table_replanning{,_drives}.csv, .md, the figure and
#                                         notebook 07 (20 worlds a vehicle)
#   snakemake --cores 2 replanning_quick  the same on 2 worlds a vehicle
#
# Neither is in `all`. One job per world, results/replanning/{vehicle}/{seed}/summary.json
# (beside it drives.npz: tracks and plans); the quick set's worlds are the full set's first.

REPLANNING = config["replanning"]


def replanning_summaries(seed_set):
    """Summary paths of every world of a seed set of replanning.seed_sets."""
    return [
        f"results/replanning/{vehicle}/{seed}/summary.json"
        for vehicle in REPLANNING["seed_sets"][seed_set]
        for seed in names.scenario_seeds(REPLANNING, seed_set, vehicle)
    ]


rule replanning_world:
    output:
        "results/replanning/{vehicle}/{seed}/summary.json",
        "results/replanning/{vehicle}/{seed}/drives.npz",
    wildcard_constraints:
        vehicle="|".join(REPLANNING["vehicles"]),
        seed=r"\d+",
    params:
        # the figure's seeds are the figure's (rule fig_replanning): not a world's setting
        settings=literal({k: v for k, v in REPLANNING.items() if k != "figure"}),
        suite=literal(SUITE),
    log:
        logfile("replanning_world", "vehicle", "seed"),
    resources:
        **res("stage"),
    shell:
        workflow_cli(
            "replanning_world",
            settings="params.settings",
            suite="params.suite",
            out="output[0]",
            vehicle="wildcards.vehicle",
            seed="wildcards.seed",
        )


rule table_replanning:
    input:
        lambda wc: replanning_summaries(wc.set),
    output:
        "figures/table_{set}_drives.csv",
        "figures/table_{set}.csv",
        "figures/table_{set}.md",
    wildcard_constraints:
        set="|".join(REPLANNING["seed_sets"]),
    log:
        logfile("table_replanning", "set"),
    resources:
        **res("light"),
    shell:
        workflow_cli(
            "table_replanning",
            summaries="input",
            drives="output[0]",
            csv="output[1]",
            md="output[2]",
        )


rule fig_replanning:
    input:
        point=f"results/replanning/single_integrator/{REPLANNING['figure']['seeds']['single_integrator']}/drives.npz",
        car=f"results/replanning/dubins/{REPLANNING['figure']['seeds']['dubins']}/drives.npz",
    output:
        "figures/fig_replanning.png",
    params:
        settings=literal(REPLANNING),
        suite=literal(SUITE),
    log:
        logfile("fig_replanning"),
    resources:
        **res("light"),
    shell:
        workflow_cli(
            "fig_replanning",
            settings="params.settings",
            suite="params.suite",
            point="input.point",
            car="input.car",
            out="output[0]",
        )


rule notebook_replanning:
    input:
        "figures/table_replanning.csv",
        "figures/table_replanning_drives.csv",
        "figures/fig_replanning.png",
        "notebooks/07_replanning.ipynb",
    output:
        notebook="results/notebooks/07_replanning.ipynb",
        config="results/notebooks/07_replanning.config.yaml",
    params:
        sections=literal({"replanning": REPLANNING}),
    log:
        logfile("notebook_replanning"),
    resources:
        **res("light"),
    shell:
        notebook_cli("07_replanning")


rule replanning:
    input:
        "figures/table_replanning.csv",
        "figures/table_replanning_drives.csv",
        "figures/table_replanning.md",
        "figures/fig_replanning.png",
        "results/notebooks/07_replanning.ipynb",
    resources:
        **res("light"),


rule replanning_quick:
    input:
        "figures/table_replanning_quick.csv",
        "figures/table_replanning_quick.md",
        "figures/fig_replanning.png",
    resources:
        **res("light"),
