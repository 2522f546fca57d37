# Real terrain (issue 6): the authors' two maps (data/terrains/) and matplotlib's
# jacksboro DEM. Per scenario: (a) pfnav's program, (b) the authors' code variant
# (hill_and_pit, c_shaped), the grid optimum and fast marching; then figures and a table.
# Settings: config key `terrains`. Each scenario takes seconds (about 30 s in all on 2 cores).

import pfnav.experiments.terrains as terrains_experiment

TERRAINS = ["hill_and_pit", "c_shaped", "dem"]


wildcard_constraints:
    terrain="|".join(TERRAINS),


rule terrain_plans:
    input:
        lambda wc: [config["terrains"][wc.terrain]["file"]]
        if "file" in config["terrains"][wc.terrain]
        else [],
    output:
        npz="results/terrains/{terrain}/plans.npz",
        json="results/terrains/{terrain}/plans.json",
    params:
        cfg=config["terrains"],
    run:
        terrains_experiment.run_scenario(params.cfg, wildcards.terrain, output.npz, output.json)


rule fig_terrain:
    input:
        npz="results/terrains/{terrain}/plans.npz",
        json="results/terrains/{terrain}/plans.json",
    output:
        "figures/fig_terrain_{terrain}.png",
    params:
        cfg=config["terrains"],
    run:
        terrains_experiment.save_terrain_figure(
            params.cfg, wildcards.terrain, input.npz, input.json, output[0]
        )


rule table_terrains:
    input:
        expand("results/terrains/{terrain}/plans.json", terrain=TERRAINS),
    output:
        csv="figures/table_terrains.csv",
        md="figures/table_terrains.md",
    run:
        terrains_experiment.stage_table(input, output.csv, output.md)


rule notebook_terrains:
    input:
        expand("results/terrains/{terrain}/plans.json", terrain=TERRAINS),
        "figures/table_terrains.md",
        "notebooks/05_terrains.ipynb",
    output:
        "results/notebooks/05_terrains.ipynb",
    shell:
        executed_notebook("05_terrains")
