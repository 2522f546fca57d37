# Every operator backend on every pipeline experiment (issue 9): config key
# `backend_comparison` (experiments x backends), one run per pair, one table.

backends_experiment = lazy_module("pfnav.experiments.backends")

BACKEND_RUNS = [
    (e, b)
    for e in config["backend_comparison"]["experiments"]
    for b in config["backend_comparison"]["backends"]
]


# results/backends/... also matches the generic `simulation` rule's results/{experiment}/
ruleorder: backend_run > simulation


rule backend_run:
    output:
        "results/backends/{experiment}/{backend}/summary.json",
    params:
        experiment=lambda wc: config[wc.experiment],
        entry=lambda wc: config["backend_comparison"]["backends"][wc.backend],
    resources:
        **res("heavy"),
    run:
        backends_experiment.run_backend(
            params.experiment,
            params.entry,
            f"results/backends/{wildcards.experiment}/{wildcards.backend}",
            f"{wildcards.experiment}/{wildcards.backend}",
        )


rule table_backends:
    input:
        [f"results/backends/{e}/{b}/summary.json" for e, b in BACKEND_RUNS],
    output:
        "figures/table_backends.csv",
    resources:
        **res("light"),
    run:
        backends_experiment.stage_table(
            [(e, b, f"results/backends/{e}/{b}") for e, b in BACKEND_RUNS], output[0]
        )


rule notebook_robustness:
    input:
        "figures/table_backends.csv",
        "figures/table_suite_quick.csv",
        "figures/table_suite_quick_statistics.csv",
        "figures/fig_suite_quick.png",
        "figures/table_dubins_logged.csv",
        "figures/fig_noise.png",
        "figures/table_scale.csv",
        "figures/fig_scale.png",
        "figures/fig_convergence.png",
        "notebooks/06_robustness.ipynb",
    output:
        notebook="results/notebooks/06_robustness.ipynb",
        config="results/notebooks/06_robustness.config.yaml",
    params:
        sections={"backend_comparison": config["backend_comparison"]},
    resources:
        **res("light"),
    run:
        execute_notebook("06_robustness", params.sections, output.notebook, output.config)
