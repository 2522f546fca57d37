# The paper's Table I (Sec. IV-A): exact NSDMD beside A-NSDMD, timed, with operator
# quality and what each operator does to Example 1 (pfnav.experiments.nsdmd_timing).
# The timing rules claim both cores (threads: 2) so that Snakemake runs nothing beside
# them: two jobs sharing the machine would inflate each other's seconds.

import pfnav.experiments.nsdmd_timing as nsdmd_timing


rule nsdmd_table_runs:
    output:
        "results/nsdmd_timing/table_runs.json",
    params:
        cfg=config["nsdmd_timing"],
    threads: 2
    run:
        nsdmd_timing.stage_table_runs(params.cfg, output[0])


rule nsdmd_scaling:
    output:
        "results/nsdmd_timing/scaling.json",
    params:
        cfg=config["nsdmd_timing"],
    threads: 2
    run:
        nsdmd_timing.stage_scaling(params.cfg, output[0])


rule nsdmd_example1:
    output:
        "results/nsdmd_timing/example1.json",
    params:
        cfg=config["nsdmd_timing"],
        example=config[config["nsdmd_timing"]["example1"]["experiment"]],
    run:
        nsdmd_timing.stage_example1(
            params.cfg, params.example, "results/nsdmd_timing", output[0]
        )


rule table1_nsdmd_timing:
    input:
        table="results/nsdmd_timing/table_runs.json",
        scaling="results/nsdmd_timing/scaling.json",
        example="results/nsdmd_timing/example1.json",
    output:
        csv="figures/table1_nsdmd_timing.csv",
        md="figures/table1_nsdmd_timing.md",
        example_csv="figures/table1_nsdmd_example1.csv",
    run:
        nsdmd_timing.stage_table(
            input.table, input.scaling, input.example, output.csv, output.md, output.example_csv
        )


rule fig_operator_scaling:
    input:
        scaling="results/nsdmd_timing/scaling.json",
        table="results/nsdmd_timing/table_runs.json",
    output:
        "figures/fig_operator_scaling.png",
    run:
        nsdmd_timing.save_fig_scaling(input.scaling, input.table, output[0])


rule notebook_nsdmd_timing:
    input:
        "results/nsdmd_timing/table_runs.json",
        "results/nsdmd_timing/scaling.json",
        "results/nsdmd_timing/example1.json",
        "figures/table1_nsdmd_timing.md",
        "figures/fig_operator_scaling.png",
        "notebooks/04_nsdmd_timing.ipynb",
    output:
        "results/notebooks/04_nsdmd_timing.ipynb",
    shell:
        executed_notebook("04_nsdmd_timing")
