# pfnav workflow: data -> operators -> solves -> simulations -> figures/tables -> notebooks.
# Every parameter lives in config/config.yaml; rules are named after what they produce.
# The default target `all`:  snakemake --cores 2   The paper's figures and tables only:
# snakemake --cores 2 paper   (the heavier targets: docs/workflow.md)
# Report (after a run):  snakemake --report report.html   Dry run:  snakemake -n
# After a killed run:  snakemake --unlock   Each job's log: logs/<rule>[/<wildcards>].log

configfile: "config/config.yaml"


# Stop before any job on an unknown key, a wrong type or a value out of range: the check
# applies workflow/schemas/*.schema.yaml (Snakemake's JSON-schema layout) and names every bad
# key path. Only the main process checks: each job reparses this file in a subprocess with
# the same config, and importing jsonschema alone costs seconds. (snakemake.utils.validate
# on the same schema is not used: it rereads a schema file at every $ref, 8 s a parse.)
if workflow.is_main_process:
    from pfnav.workflow.config_schema import validate_config

    validate_config(config)


include: "workflow/rules/common.smk"
include: "workflow/rules/single_integrator.smk"
include: "workflow/rules/dubins.smk"
include: "workflow/rules/astar.smk"
include: "workflow/rules/terrains.smk"
include: "workflow/rules/nsdmd_timing.smk"
include: "workflow/rules/suite.smk"
include: "workflow/rules/suite_cli.smk"
include: "workflow/rules/replanning.smk"
include: "workflow/rules/backends.smk"
include: "workflow/rules/scale.smk"
include: "workflow/rules/dubins_logged.smk"
include: "workflow/rules/noise.smk"
include: "workflow/rules/dubins_planners.smk"


#: the paper's figures and tables (Example 1 Fig. 1, Example 2 Figs. 3-4 with the curvature
#: run, the A* comparison Fig. 2 / Table II, Table I at the paper's sizes) and their notebooks
PAPER = [
    "results/single_integrator/summary.json",
    expand("figures/table_{e}_summary.csv", e=["single_integrator", *DUBINS_RUNS]),
    "figures/fig1_single_integrator.png",
    "results/notebooks/01_single_integrator.ipynb",
    "results/dubins/summary.json",
    "results/dubins_curvature/summary.json",
    "figures/fig3_dubins.png",
    "figures/fig4_dubins_controls.png",
    "results/notebooks/02_dubins.ipynb",
    "figures/fig2_astar_comparison.png",
    "figures/table2_astar_comparison.csv",
    "figures/table2_astar_comparison.md",
    "results/notebooks/03_astar_comparison.ipynb",
    "figures/table1_nsdmd_timing.csv",
    "figures/table1_nsdmd_timing.md",
    "figures/table1_nsdmd_example1.csv",
    "results/notebooks/04_nsdmd_timing.ipynb",
]

#: beyond the paper, the light part: the real terrains, every backend on every experiment
#: but the car's A-NSDMD runs, Example 2 from logged drives, process noise
EXTENSIONS = [
    expand("figures/fig_terrain_{t}.png", t=TERRAINS),
    "figures/table_terrains.csv",
    "figures/table_terrains.md",
    "results/notebooks/05_terrains.ipynb",
    "figures/table_backends_quick.csv",
    "figures/table_dubins_logged.csv",
    "figures/table_dubins_logged.md",
    "figures/fig_noise.png",
    "figures/table_noise.csv",
]

#: the resolution sweep to 100^2 centres and the refinement at equal seconds (scale.smk)
SCALE_FIGURES = [
    "figures/table_scale.csv",
    "figures/fig_scale.png",
    "figures/fig_convergence.png",
    "figures/table_refinement.csv",
    "figures/fig_refinement.png",
]


def flatten(items):
    """The paths of a list that may hold lists (expand's) of paths."""
    for item in items:
        if isinstance(item, str):
            yield item
        else:
            yield from flatten(item)


#: the artefacts of each target whose tables the README and docs/ render: after them,
#: rule rendered_pages renders the pages again, so that they match what the run wrote
TARGET_FILES = {
    "all": [*PAPER, *EXTENSIONS],
    "paper": PAPER,
    "scale": SCALE_FIGURES,
    "robustness": [
        *EXTENSIONS,
        "figures/table_suite_quick.csv",
        "figures/table_suite_quick_statistics.csv",
        "figures/fig_suite_quick.png",
        *SCALE_FIGURES,
        "results/notebooks/06_robustness.ipynb",
    ],
}


rule all:
    default_target: True
    input:
        TARGET_FILES["all"],
        "results/rendered_pages/all.txt",


rule paper:
    input:
        TARGET_FILES["paper"],
        "results/rendered_pages/paper.txt",
    resources:
        **res("light"),


rule scale:
    input:
        TARGET_FILES["scale"],
        "results/rendered_pages/scale.txt",
    resources:
        **res("light"),


rule robustness:
    input:
        TARGET_FILES["robustness"],
        "results/rendered_pages/robustness.txt",
    resources:
        **res("light"),


rule rendered_pages:
    input:
        lambda wc: list(flatten(TARGET_FILES[wc.target])),
    output:
        "results/rendered_pages/{target}.txt",
    wildcard_constraints:
        target="|".join(TARGET_FILES),
    log:
        logfile("rendered_pages", "target"),
    resources:
        **res("light"),
    shell:
        workflow_cli("rendered_pages", out="output[0]")
