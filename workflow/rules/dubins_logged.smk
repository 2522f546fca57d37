# Example 2 learned from logged drives (issue 13): drive log -> chain by local regression
# -> the generic solution stage -> closed loop -> a table beside `dubins`.
# The log stands in for the snapshots: the generic `snapshots`/`operators`/`simulation`
# rules would also match results/dubins_logged/..., so these rules take precedence.

dubins_logged = lazy_module("pfnav.experiments.dubins_logged")

LOGGED = "dubins_logged"


ruleorder: logged_operators > operators
ruleorder: logged_simulation > simulation


rule drive_log:
    output:
        f"results/{LOGGED}/drives.npz",
    params:
        cfg=names.stage_config(config[LOGGED], "snapshots"),
    resources:
        **res("light"),
    run:
        dubins_logged.stage_drive_log(params.cfg, output[0], LOGGED)


rule logged_operators:
    input:
        f"results/{LOGGED}/drives.npz",
    output:
        operators=f"results/{LOGGED}/operators.npz",
        coverage=f"results/{LOGGED}/coverage.json",
    params:
        cfg=names.stage_config(config[LOGGED], "operators"),
    resources:
        **res("heavy"),
    run:
        dubins_logged.stage_logged_operators(
            params.cfg, input[0], output.operators, output.coverage, LOGGED
        )


rule logged_simulation:
    input:
        drives=f"results/{LOGGED}/drives.npz",
        operators=f"results/{LOGGED}/operators.npz",
        npz=f"results/{LOGGED}/solution.npz",
        json=f"results/{LOGGED}/solution.json",
    output:
        trajectories=f"results/{LOGGED}/trajectories.npz",
        metrics=f"results/{LOGGED}/metrics.csv",
        summary=f"results/{LOGGED}/summary.json",
    params:
        cfg=names.stage_config(config[LOGGED], "simulation"),
    resources:
        **res("heavy"),
    run:
        pipeline.stage_simulation(
            params.cfg,
            input.drives,
            input.operators,
            input.npz,
            input.json,
            output.trajectories,
            output.metrics,
            output.summary,
            LOGGED,
        )


rule table_dubins_logged:
    input:
        "results/dubins/summary.json",
        f"results/{LOGGED}/summary.json",
        f"results/{LOGGED}/coverage.json",
    output:
        csv="figures/table_dubins_logged.csv",
        md="figures/table_dubins_logged.md",
    resources:
        **res("light"),
    run:
        dubins_logged.save_table(
            {"dubins": "results/dubins", LOGGED: f"results/{LOGGED}"}, output.csv, output.md
        )
