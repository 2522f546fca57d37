"""Tests of the pfnav command line (pfnav.cli)."""
