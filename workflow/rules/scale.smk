# Resolution and scale (issue 10): each case (map, backend, side^2 centres) runs data ->
# operators -> program -> closed loop with seconds and peak memory per stage; the table
# and two figures collect the cases. figures/table_scale.csv (sides scale.sides) is the
# regular target; the large sides (scale.sides_large) are their own target,
# figures/table_scale_large.csv, so a full run does not wait for them.

import pfnav.experiments.scale as scale_experiment

SCALE = config["scale"]


def scale_cases(sides):
    return [
        f"results/scale/{scale_experiment.case_name(m, b, s)}.json"
        for m in SCALE["maps"]
        for b in SCALE["backends"]
        for s in sides
    ]


rule scale_case:
    output:
        "results/scale/{map}_{backend}_{side}.json",
    wildcard_constraints:
        map=r"[a-z0-9]+",
        backend=r"[a-z0-9]+",
        side=r"\d+",
    params:
        scale=SCALE,
        # only the config section (or scenario of it) the case's map is taken from
        experiments=lambda wc: scale_experiment.map_sources(SCALE, config, wc.map),
    resources:
        **res("heavy"),
    run:
        scale_experiment.stage_case(
            params.scale,
            params.experiments,
            wildcards.map,
            wildcards.backend,
            int(wildcards.side),
            output[0],
        )


rule table_scale:
    input:
        scale_cases(SCALE["sides"]),
    output:
        "figures/table_scale.csv",
    resources:
        **res("light"),
    run:
        scale_experiment.stage_table(input, output[0])


rule table_scale_large:
    input:
        scale_cases(SCALE["sides"] + SCALE["sides_large"]),
    output:
        "figures/table_scale_large.csv",
    resources:
        **res("light"),
    run:
        scale_experiment.stage_table(input, output[0])


rule fig_scale:
    input:
        "figures/table_scale{size}.csv",
    output:
        "figures/fig_scale{size}.png",
    wildcard_constraints:
        size=r"(_large)?",
    resources:
        **res("light"),
    run:
        scale_experiment.save_fig_scale(input[0], output[0])


rule fig_convergence:
    input:
        "figures/table_scale{size}.csv",
    output:
        "figures/fig_convergence{size}.png",
    wildcard_constraints:
        size=r"(_large)?",
    resources:
        **res("light"),
    run:
        scale_experiment.save_fig_convergence(input[0], output[0])
