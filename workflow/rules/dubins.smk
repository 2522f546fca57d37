# The paper's Example 2 (Figs. 3 and 4): the Dubins car on b3, without (config key `dubins`)
# and with (`dubins_curvature`) the curvature constraint. The summaries
# results/{dubins,dubins_curvature}/summary.json come from the generic rules (common.smk);
# dubins_curvature reuses dubins' snapshots and operators (scene_from in the config).

dubins = lazy_module("pfnav.experiments.dubins")

DUBINS_RUNS = [r for r in names.DUBINS_RUNS if r in config]


rule fig3_dubins:
    input:
        expand("results/{run}/summary.json", run=DUBINS_RUNS),
        expand("results/{run}/trajectories.npz", run=DUBINS_RUNS),
    output:
        report("figures/fig3_dubins.png", caption="../report/fig3_dubins.rst", category="Example 2"),
    params:
        cfgs={run: config[run] for run in DUBINS_RUNS},
    resources:
        **res("light"),
    run:
        dubins.save_fig3(params.cfgs, {r: f"results/{r}" for r in DUBINS_RUNS}, output[0])


rule fig4_dubins_controls:
    input:
        expand("results/{run}/summary.json", run=DUBINS_RUNS),
        expand("results/{run}/trajectories.npz", run=DUBINS_RUNS),
    output:
        report(
            "figures/fig4_dubins_controls.png",
            caption="../report/fig4_dubins_controls.rst",
            category="Example 2",
        ),
    params:
        cfgs={run: config[run] for run in DUBINS_RUNS},
    resources:
        **res("light"),
    run:
        dubins.save_fig4(params.cfgs, {r: f"results/{r}" for r in DUBINS_RUNS}, output[0])


rule notebook_dubins:
    input:
        expand("results/{run}/summary.json", run=DUBINS_RUNS),
        "figures/fig3_dubins.png",
        "figures/fig4_dubins_controls.png",
        "notebooks/02_dubins.ipynb",
    output:
        notebook="results/notebooks/02_dubins.ipynb",
        config="results/notebooks/02_dubins.config.yaml",
    params:
        sections={run: config[run] for run in DUBINS_RUNS},
    resources:
        **res("light"),
    run:
        execute_notebook("02_dubins", params.sections, output.notebook, output.config)
