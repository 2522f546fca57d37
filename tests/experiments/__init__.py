"""Tests of the experiments (pfnav.experiments)."""
