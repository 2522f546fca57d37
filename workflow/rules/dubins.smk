# The paper's Example 2 (Figs. 3 and 4): the Dubins car on b3, without (config key `dubins`)
# and with (`dubins_curvature`) the curvature constraint. The summaries
# results/{dubins,dubins_curvature}/summary.json come from the generic rules (common.smk).

import pfnav.experiments.dubins as dubins

DUBINS_RUNS = ("dubins", "dubins_curvature")


rule fig3_dubins:
    input:
        expand("results/{run}/summary.json", run=DUBINS_RUNS),
        expand("results/{run}/trajectories.npz", run=DUBINS_RUNS),
    output:
        "figures/fig3_dubins.png",
    params:
        cfgs={run: config[run] for run in DUBINS_RUNS},
    run:
        dubins.save_fig3(params.cfgs, {r: f"results/{r}" for r in DUBINS_RUNS}, output[0])


rule fig4_dubins_controls:
    input:
        expand("results/{run}/summary.json", run=DUBINS_RUNS),
        expand("results/{run}/trajectories.npz", run=DUBINS_RUNS),
    output:
        "figures/fig4_dubins_controls.png",
    params:
        cfgs={run: config[run] for run in DUBINS_RUNS},
    run:
        dubins.save_fig4(params.cfgs, {r: f"results/{r}" for r in DUBINS_RUNS}, output[0])


rule notebook_dubins:
    input:
        expand("results/{run}/summary.json", run=DUBINS_RUNS),
        "figures/fig3_dubins.png",
        "figures/fig4_dubins_controls.png",
        "notebooks/02_dubins.ipynb",
    output:
        "results/notebooks/02_dubins.ipynb",
    shell:
        executed_notebook("02_dubins")
