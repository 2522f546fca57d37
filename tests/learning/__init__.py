"""Tests of basis, data, operators and the chain (pfnav.learning)."""
