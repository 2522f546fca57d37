"""Tests of config-driven scenarios and the Snakemake stages (pfnav.workflow)."""
