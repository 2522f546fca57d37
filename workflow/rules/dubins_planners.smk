# Issue 12: Example 2's Dubins car against OMPL (config key `dubins_planners`). Its own
# target, not part of the default run (80 CPU minutes of planning):
#   snakemake --cores 2 dubins_planners
# The planning jobs read only the config (sets, map, starts, planner settings), never
# results/dubins*/, so a change of pfnav's program reruns only the table and the figure.

import math

dubins_planners = lazy_module("pfnav.experiments.dubins_planners")
dubins_binding = lazy_module("pfnav.experiments.dubins_binding")

DP_JOBS = names.dubins_planner_jobs(config)
BINDING = config["dubins_planners"]["binding"]
BINDING_TABLE = names.dubins_binding_case_dir(BINDING["table_shape"])
BINDING_CASES = [names.dubins_binding_case_dir(s) for s in BINDING["convergence_shapes"]]
BINDING_DIRS = {r: f"{BINDING_TABLE}/{r}" for r in names.DUBINS_RUNS}


wildcard_constraints:
    dp_run="|".join(names.DUBINS_RUNS),
    dp_planner="[a-z_]+",
    dp_budget="[0-9.]+",
    dp_shape=r"\d+x\d+x\d+",


rule ompl_paths:
    output:
        npz="results/dubins_planners/{dp_run}/{dp_planner}_{dp_budget}s.npz",
        csv="results/dubins_planners/{dp_run}/{dp_planner}_{dp_budget}s.csv",
    params:
        spec=lambda wc: literal(
            dubins_planners.job_spec(config, wc.dp_run, wc.dp_planner, float(wc.dp_budget))
        ),
    log:
        logfile("ompl_paths", "dp_run", "dp_planner", "dp_budget"),
    resources:
        **res("heavy"),
    shell:
        workflow_cli("ompl_paths", spec="params.spec", npz="output.npz", csv="output.csv")


rule table_dubins_planners:
    input:
        jobs=[names.dubins_planner_job_name(*j) + ".csv" for j in DP_JOBS],
        summaries=expand("results/{run}/summary.json", run=names.DUBINS_RUNS),
        solutions=expand("results/{run}/solution.json", run=names.DUBINS_RUNS),
        metrics=expand("results/{run}/metrics.csv", run=names.DUBINS_RUNS),
        trajectories=expand("results/{run}/trajectories.npz", run=names.DUBINS_RUNS),
        binding=f"{BINDING_TABLE}/case.json",
    output:
        "figures/table_dubins_planners.csv",
    params:
        cfg=literal({k: config[k] for k in ("dubins_planners", *names.DUBINS_RUNS)}),
        jobs=literal({j: names.dubins_planner_job_name(*j) + ".csv" for j in DP_JOBS}),
        results_dirs=literal({r: f"results/{r}" for r in names.DUBINS_RUNS}),
        binding_dirs=literal(BINDING_DIRS),
    log:
        logfile("table_dubins_planners"),
    resources:
        **res("light"),
    shell:
        workflow_cli(
            "table_dubins_planners",
            cfg="params.cfg",
            jobs="params.jobs",
            results_dirs="params.results_dirs",
            out="output[0]",
            binding_dirs="params.binding_dirs",
        )


rule fig_dubins_planners:
    input:
        "figures/table_dubins_planners.csv",
        [names.dubins_planner_job_name(*j) + ".npz" for j in DP_JOBS],
        expand("results/{run}/trajectories.npz", run=names.DUBINS_RUNS),
        f"{BINDING_TABLE}/case.json",
    output:
        "figures/fig_dubins_planners.png",
    params:
        cfg=literal({k: config[k] for k in ("dubins_planners", *names.DUBINS_RUNS)}),
        jobs=literal({j: names.dubins_planner_job_name(*j) + ".npz" for j in DP_JOBS}),
        results_dirs=literal({r: f"results/{r}" for r in names.DUBINS_RUNS}),
        binding_dirs=literal(BINDING_DIRS),
    log:
        logfile("fig_dubins_planners"),
    resources:
        **res("light"),
    shell:
        workflow_cli(
            "fig_dubins_planners",
            cfg="params.cfg",
            jobs="params.jobs",
            table="input[0]",
            results_dirs="params.results_dirs",
            out="output[0]",
            binding_dirs="params.binding_dirs",
        )


rule dubins_binding_case:
    # both runs at one basis shape with the binding budget; reads only their config
    output:
        # each run's artefacts beside it (none for a run the program refused)
        "results/dubins_binding/{dp_shape}/case.json",
    params:
        sections=lambda wc: literal(
            dubins_binding.case_sections(config, dubins_binding.parse_shape(wc.dp_shape))
        ),
    log:
        logfile("dubins_binding_case", "dp_shape"),
    resources:
        **res("heavy"),
    shell:
        workflow_cli(
            "dubins_binding_case",
            sections="params.sections",
            case_dir="results/dubins_binding/{wildcards.dp_shape}",
        )


rule table_dubins_convergence:
    input:
        cases=[f"{d}/case.json" for d in BINDING_CASES],
        planners="figures/table_dubins_planners.csv",
    output:
        "figures/table_dubins_convergence.csv",
    params:
        cases=literal(
            {d.rsplit("/", 1)[1]: f"{d}/case.json" for d in BINDING_CASES}
        ),
    log:
        logfile("table_dubins_convergence"),
    resources:
        **res("light"),
    shell:
        workflow_cli(
            "table_dubins_convergence",
            cases="params.cases",
            planners="input.planners",
            out="output[0]",
        )


rule fig_dubins_convergence:
    input:
        table="figures/table_dubins_convergence.csv",
        planners="figures/table_dubins_planners.csv",
    output:
        "figures/fig_dubins_convergence.png",
    params:
        target=literal(float(BINDING["target"])),
        paper_centres=literal(
            {r: math.prod(config[r]["basis"]["shape"]) for r in names.DUBINS_RUNS}
        ),
    log:
        logfile("fig_dubins_convergence"),
    resources:
        **res("light"),
    shell:
        workflow_cli(
            "fig_dubins_convergence",
            table="input.table",
            planners="input.planners",
            target="params.target",
            paper_centres="params.paper_centres",
            out="output[0]",
        )


rule dubins_planners:
    input:
        "figures/table_dubins_planners.csv",
        "figures/fig_dubins_planners.png",
        "figures/table_dubins_convergence.csv",
        "figures/fig_dubins_convergence.png",
    resources:
        **res("light"),

