"""The experiments: one module per experiment, composing the library (tables, figures).

======================  =============================================================
module                  experiment
======================  =============================================================
``dubins``              Example 2, the Dubins car (paper Fig. 3)
``astar``               the A* comparison (paper Sec. V, Fig. 4)
``nsdmd_timing``        Table I: A-NSDMD against NSDMD (with ``nsdmd_example1``,
                        ``nsdmd_table``)
``terrains``            the authors' maps and the DEM
``backend_comparison``  every operator backend on Examples 1 and 2
``scale``               seconds, memory and path quality against the basis size (with
                        ``scale_tables``, ``scale_refinement``)
``dubins_logged``       Example 2 learned from a drive log
``noise``               the process-noise sweep against pure pursuit
``diffusion_accuracy``  the diffusion learned back from noisy logs
``dubins_planners``     Example 2's car against OMPL's planners
``suite``               the random-scenario suite on the pipeline
``suite_cli``           ``pfnav plan`` with its defaults on the suite's scenarios
``replanning``          driving into an unknown map, replanning from what was seen
``summary_table``       the summary table of every experiment
======================  =============================================================
"""
