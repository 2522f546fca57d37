# The random-scenario suite (issue 9): seeded random maps, obstacles, starts and targets
# for the single integrator and the Dubins car (pfnav.workflow.random_scenarios), each run through the
# generic pipeline with every backend of config `suite.backends`, with the soundness
# check and the cost ratio to fast marching (pfnav.experiments.suite).
#
#   snakemake --cores 2 suite_quick     10 seeds per vehicle (meant for the default run)
#   snakemake --cores 2 suite           50 single-integrator and 20 Dubins seeds
#   snakemake --cores 2 suite_heldout   the held-out seed range (from 1000)
#
# One job per scenario, results/suite/{vehicle}/{backend}/{seed}/summary.json, so that a
# cluster executor can fan the suite out. Its params are the scenario's whole config, so
# a change of any frozen setting reruns exactly the scenarios it changes.

scenarios = lazy_module("pfnav.workflow.random_scenarios")

SUITE = config["suite"]


def suite_summaries(seed_set):
    return [
        f"results/suite/{vehicle}/{backend}/{seed}/summary.json"
        for vehicle in SUITE["seed_sets"][seed_set]
        for backend in SUITE["seed_set_backends"].get(seed_set, SUITE["backends"])
        for seed in names.scenario_seeds(SUITE, seed_set, vehicle)
    ]


# results/suite/... also matches the generic `simulation` rule's results/{experiment}/
ruleorder: suite_scenario > simulation


rule suite_scenario:
    output:
        "results/suite/{vehicle}/{backend}/{seed}/summary.json",
    wildcard_constraints:
        vehicle="|".join(SUITE["vehicles"]),
        backend="|".join(SUITE["backends"]),
        seed=r"\d+",
    params:
        cfg=lambda wc: literal(
            scenarios.random_scenario(wc.vehicle, int(wc.seed), SUITE, wc.backend)
        ),
        soundness=literal(SUITE["soundness"]),
    log:
        logfile("suite_scenario", "vehicle", "backend", "seed"),
    resources:
        **res("heavy"),
    shell:
        workflow_cli(
            "suite_scenario",
            cfg="params.cfg",
            soundness="params.soundness",
            out="output[0]",
            vehicle="wildcards.vehicle",
            backend="wildcards.backend",
            seed="wildcards.seed",
        )


rule table_suite:
    input:
        lambda wc: suite_summaries(wc.seed_set),
    output:
        "figures/table_{seed_set}.csv",
    wildcard_constraints:
        seed_set="|".join(SUITE["seed_sets"]),
    log:
        logfile("table_suite", "seed_set"),
    resources:
        **res("light"),
    shell:
        workflow_cli("table_suite", summaries="input", out="output[0]")


rule table_suite_statistics:
    input:
        "figures/table_{seed_set}.csv",
    output:
        "figures/table_{seed_set}_statistics.csv",
    wildcard_constraints:
        seed_set="|".join(SUITE["seed_sets"]),
    log:
        logfile("table_suite_statistics", "seed_set"),
    resources:
        **res("light"),
    shell:
        workflow_cli("table_suite_statistics", table="input[0]", out="output[0]")


rule fig_suite:
    input:
        "figures/table_{seed_set}.csv",
    output:
        "figures/fig_{seed_set}.png",
    wildcard_constraints:
        seed_set="|".join(SUITE["seed_sets"]),
    log:
        logfile("fig_suite", "seed_set"),
    resources:
        **res("light"),
    shell:
        workflow_cli("fig_suite", table="input[0]", out="output[0]")


rule suite:
    input:
        "figures/table_suite.csv",
        "figures/table_suite_statistics.csv",
        "figures/fig_suite.png",
    resources:
        **res("light"),


rule suite_quick:
    input:
        "figures/table_suite_quick.csv",
        "figures/table_suite_quick_statistics.csv",
        "figures/fig_suite_quick.png",
    resources:
        **res("light"),


rule suite_heldout:
    input:
        "figures/table_suite_heldout.csv",
        "figures/table_suite_heldout_statistics.csv",
        "figures/fig_suite_heldout.png",
    resources:
        **res("light"),

