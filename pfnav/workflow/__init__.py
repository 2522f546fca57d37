"""What the Snakemake workflow runs: config-driven scenarios, stages, names, figures.

=====================  ============================================================
module                 holds
=====================  ============================================================
``scenario``           one experiment's scenario from its config section;
                       :func:`load_config`
``random_scenarios``   seeded random scenarios of the suite (a config per seed)
``config_schema``      the config's validation against the shipped schemas
``names``              what the Snakefile reads while parsing: runs, seeds, artefacts
``pipeline``           the stages data -> operators -> solve -> simulate, one artefact
                       each
``cli``                the one entry point of every rule (``python -m pfnav.workflow.cli``)
``notebook``           the artefact paths a notebook shows
``plotting``           terrain maps, sets and trajectories as figures
``tables``             markdown pipe tables (``figures/*.md``, the rendered pages)
=====================  ============================================================

Algorithms live in the other subpackages; this one composes them for the workflow.
"""
