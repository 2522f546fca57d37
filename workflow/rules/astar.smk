# The paper's A* comparison (Sec. V, Fig. 2, Table II): P-F against A* as the paper
# configures it, the exact grid optimum and the continuous optimum (fast marching), every
# path scored by one metric. Snapshots and operators come from the generic rules
# (results/astar/snapshots.npz, results/astar/operators.npz) in common.smk.

astar_experiment = lazy_module("pfnav.experiments.astar")


rule astar_comparison:
    input:
        "results/astar/operators.npz",
    output:
        npz="results/astar/comparison.npz",
        csv="results/astar/comparison.csv",
        json="results/astar/comparison.json",
    params:
        cfg=config["astar"],
    resources:
        **res("stage"),
    run:
        astar_experiment.stage_comparison(
            params.cfg, input[0], output.npz, output.csv, output.json, "astar"
        )


rule table2_astar_comparison:
    input:
        csv="results/astar/comparison.csv",
        json="results/astar/comparison.json",
    output:
        csv=report(
            "figures/table2_astar_comparison.csv",
            caption="../report/table2_astar_comparison.rst",
            category="A* comparison",
        ),
        md="figures/table2_astar_comparison.md",
    resources:
        **res("light"),
    run:
        astar_experiment.stage_table(input.csv, input.json, output.csv, output.md)


rule fig2_astar_comparison:
    input:
        "results/astar/comparison.npz",
        "results/astar/comparison.csv",
        "results/astar/comparison.json",
    output:
        report(
            "figures/fig2_astar_comparison.png",
            caption="../report/fig2_astar_comparison.rst",
            category="A* comparison",
        ),
    params:
        cfg=config["astar"],
    resources:
        **res("light"),
    run:
        astar_experiment.save_fig2(params.cfg, "results/astar", output[0])


rule notebook_astar_comparison:
    input:
        "results/astar/comparison.json",
        "figures/table2_astar_comparison.md",
        "figures/fig2_astar_comparison.png",
        "notebooks/03_astar_comparison.ipynb",
    output:
        notebook="results/notebooks/03_astar_comparison.ipynb",
        config="results/notebooks/03_astar_comparison.config.yaml",
    params:
        sections={"astar": config["astar"]},
    resources:
        **res("light"),
    run:
        execute_notebook("03_astar_comparison", params.sections, output.notebook, output.config)
