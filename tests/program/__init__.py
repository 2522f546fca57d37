"""Tests of the convex program and its solves (pfnav.program)."""
