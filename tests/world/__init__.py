"""Tests of sets, terrain, dynamics (pfnav.world)."""
