# Noise sweep (issue 13): density feedback of the solved Examples 1 and 2 against a
# pure-pursuit follower of the fast-marching path, under the same noise and seeds.

noise_sweep = lazy_module("pfnav.experiments.noise")

NOISE_EXAMPLES = list(config["noise"]["examples"])


rule noise_sweep:
    input:
        expand("results/{ex}/solution.npz", ex=NOISE_EXAMPLES),
    output:
        csv="results/noise/sweep.csv",
        json="results/noise/sweep.json",
    params:
        cfgs={ex: names.stage_config(config[ex], "simulation") for ex in NOISE_EXAMPLES},
        noise=config["noise"],
    resources:
        **res("heavy"),
    run:
        noise_sweep.stage_noise_sweep(
            params.cfgs,
            {ex: f"results/{ex}/solution.npz" for ex in NOISE_EXAMPLES},
            params.noise,
            output.csv,
            output.json,
        )


rule fig_noise:
    input:
        "results/noise/sweep.csv",
    output:
        "figures/fig_noise.png",
    resources:
        **res("light"),
    run:
        noise_sweep.save_fig_noise(input[0], output[0])


rule table_noise:
    input:
        "results/noise/sweep.csv",
    output:
        "figures/table_noise.csv",
    resources:
        **res("light"),
    run:
        noise_sweep.save_table(input[0], output[0])
