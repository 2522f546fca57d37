"""Tests of pfnav's top-level modules (pfnav.profiling)."""
