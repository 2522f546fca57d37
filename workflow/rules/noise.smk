# Noise sweep (issues 13, 22): the noise-free plans of Examples 1 and 2, noise-aware plans
# (the chain with the diffusion of s; with and without a collision-probability budget) and
# a pure-pursuit follower of the fast-marching path, under the same noise and seeds.

NOISE_EXAMPLES = list(config["noise"]["examples"])


rule noise_sweep:
    input:
        expand("results/{ex}/solution.npz", ex=NOISE_EXAMPLES),
        expand("results/{ex}/solution.json", ex=NOISE_EXAMPLES),
        [f"results/{scene_of(ex)}/snapshots.npz" for ex in NOISE_EXAMPLES],
    output:
        csv="results/noise/sweep.csv",
        json="results/noise/sweep.json",
    params:
        cfgs=literal({ex: names.stage_config(config[ex], "simulation") for ex in NOISE_EXAMPLES}),
        solutions=literal({ex: f"results/{ex}/solution.npz" for ex in NOISE_EXAMPLES}),
        records=literal({ex: f"results/{ex}/solution.json" for ex in NOISE_EXAMPLES}),
        snapshots=literal(
            {ex: f"results/{scene_of(ex)}/snapshots.npz" for ex in NOISE_EXAMPLES}
        ),
        noise=literal(config["noise"]),
    log:
        logfile("noise_sweep"),
    resources:
        **res("heavy"),
    shell:
        workflow_cli(
            "noise_sweep",
            cfgs="params.cfgs",
            solutions="params.solutions",
            records="params.records",
            snapshots="params.snapshots",
            noise="params.noise",
            csv="output.csv",
            json="output.json",
        )


rule fig_noise:
    input:
        "results/noise/sweep.csv",
    output:
        "figures/fig_noise.png",
    log:
        logfile("fig_noise"),
    resources:
        **res("light"),
    shell:
        workflow_cli("fig_noise", sweep="input[0]", out="output[0]")


rule table_noise:
    input:
        "results/noise/sweep.csv",
    output:
        "figures/table_noise.csv",
    log:
        logfile("table_noise"),
    resources:
        **res("light"),
    shell:
        workflow_cli("table_noise", sweep="input[0]", out="output[0]")
