"""Tests of the planning core (pfnav.planning)."""
