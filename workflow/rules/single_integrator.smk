# The paper's Example 1 (Fig. 1): single integrator on b1 with obstacle Xu1.

plotting = lazy_module("pfnav.plotting")


rule fig1_single_integrator:
    input:
        summary="results/single_integrator/summary.json",
        trajectories="results/single_integrator/trajectories.npz",
    output:
        report(
            "figures/fig1_single_integrator.png",
            caption="../report/fig1_single_integrator.rst",
            category="Example 1",
        ),
    params:
        cfg=config["single_integrator"],
    resources:
        **res("light"),
    run:
        plotting.save_fig1(params.cfg, "results/single_integrator", output[0])


rule notebook_single_integrator:
    input:
        "results/single_integrator/summary.json",
        "figures/fig1_single_integrator.png",
        "notebooks/01_single_integrator.ipynb",
    output:
        notebook="results/notebooks/01_single_integrator.ipynb",
        config="results/notebooks/01_single_integrator.config.yaml",
    params:
        sections={"single_integrator": config["single_integrator"]},
    resources:
        **res("light"),
    run:
        execute_notebook("01_single_integrator", params.sections, output.notebook, output.config)
