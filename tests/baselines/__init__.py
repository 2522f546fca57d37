"""Tests of baseline planners and path metrics (pfnav.baselines)."""
