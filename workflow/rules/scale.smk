# Resolution and scale (issue 10): each case (map, backend, side^2 centres) runs data ->
# operators -> program -> closed loop with seconds and peak memory per stage; the table
# and two figures collect the cases. figures/table_scale.csv (sides scale.sides) is the
# regular target; the large sides (scale.sides_large) are their own target,
# figures/table_scale_large.csv, so a full run does not wait for them.

scale_experiment = lazy_module("pfnav.experiments.scale")

SCALE = config["scale"]


def scale_cases(sides):
    return [
        f"results/scale/{names.scale_case_name(m, b, s)}.json"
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
        # what a case reads: not the sides, nor the refinement settings
        scale=literal(
            {k: v for k, v in SCALE.items() if k not in ("sides", "sides_large", "refinement")}
        ),
        # only the config section (or scenario of it) the case's map is taken from
        experiments=lambda wc: literal(scale_experiment.map_sources(SCALE, config, wc.map)),
    log:
        logfile("scale_case", "map", "backend", "side"),
    resources:
        **res("heavy"),
    shell:
        workflow_cli(
            "scale_case",
            scale="params.scale",
            experiments="params.experiments",
            map="wildcards.map",
            backend="wildcards.backend",
            side="wildcards.side",
            out="output[0]",
        )


rule table_scale:
    input:
        scale_cases(SCALE["sides"]),
    output:
        "figures/table_scale.csv",
    log:
        logfile("table_scale"),
    resources:
        **res("light"),
    shell:
        workflow_cli("table_scale", cases="input", out="output[0]")


rule table_scale_large:
    input:
        scale_cases(SCALE["sides"] + SCALE["sides_large"]),
    output:
        "figures/table_scale_large.csv",
    log:
        logfile("table_scale_large"),
    resources:
        **res("light"),
    shell:
        workflow_cli("table_scale", cases="input", out="output[0]")


rule fig_scale:
    input:
        "figures/table_scale{size}.csv",
    output:
        "figures/fig_scale{size}.png",
    wildcard_constraints:
        size=r"(_large)?",
    log:
        logfile("fig_scale{size}"),
    resources:
        **res("light"),
    shell:
        workflow_cli("fig_scale", table="input[0]", out="output[0]")


rule fig_convergence:
    input:
        "figures/table_scale{size}.csv",
    output:
        "figures/fig_convergence{size}.png",
    wildcard_constraints:
        size=r"(_large)?",
    log:
        logfile("fig_convergence{size}"),
    resources:
        **res("light"),
    shell:
        workflow_cli("fig_convergence", table="input[0]", out="output[0]")


# Resolution where it matters (pfnav.planning.refinement): solve on coarse^2 centres, then on fine^2
# centres restricted to the corridor the coarse density uses; figures/table_refinement.csv
# sets each pair of scale.refinement.pairs against the uniform grids of scale.sides at
# equal CPU seconds; figures/table_refinement_large.csv adds scale.refinement.pairs_large.
def refined_cases(pairs):
    return [
        f"results/scale/refined/{names.scale_refined_name(m, b, c, f)}.json"
        for m in SCALE["maps"]
        for b in SCALE["backends"]
        for c, f in pairs
    ]


def refinement_pairs(size):
    r = SCALE["refinement"]
    return r["pairs"] + (r["pairs_large"] if size else [])


rule scale_refined_case:
    output:
        "results/scale/refined/{map}_{backend}_{coarse}_{fine}.json",
    wildcard_constraints:
        map=r"[a-z0-9]+",
        backend=r"[a-z0-9]+",
        coarse=r"\d+",
        fine=r"\d+",
    params:
        # what a refined case reads: not the lists of sides and pairs
        scale=literal(
            {
                **{
                    k: v
                    for k, v in SCALE.items()
                    if k not in ("sides", "sides_large", "refinement", "reference_solve")
                },
                "refinement": {
                    k: v
                    for k, v in SCALE["refinement"].items()
                    if k not in ("pairs", "pairs_large")
                },
            }
        ),
        experiments=lambda wc: literal(scale_experiment.map_sources(SCALE, config, wc.map)),
    log:
        logfile("scale_refined_case", "map", "backend", "coarse", "fine"),
    resources:
        **res("heavy"),
    shell:
        workflow_cli(
            "scale_refined_case",
            scale="params.scale",
            experiments="params.experiments",
            map="wildcards.map",
            backend="wildcards.backend",
            coarse="wildcards.coarse",
            fine="wildcards.fine",
            out="output[0]",
        )


rule table_refinement:
    input:
        uniform=scale_cases(SCALE["sides"]),
        refined=lambda wc: refined_cases(refinement_pairs(wc.size)),
    output:
        "figures/table_refinement{size}.csv",
    wildcard_constraints:
        size=r"(_large)?",
    log:
        logfile("table_refinement{size}"),
    resources:
        **res("light"),
    shell:
        workflow_cli(
            "table_refinement", uniform="input.uniform", refined="input.refined", out="output[0]"
        )


rule fig_refinement:
    input:
        "figures/table_refinement{size}.csv",
    output:
        "figures/fig_refinement{size}.png",
    wildcard_constraints:
        size=r"(_large)?",
    log:
        logfile("fig_refinement{size}"),
    resources:
        **res("light"),
    shell:
        workflow_cli("fig_refinement", table="input[0]", out="output[0]")
