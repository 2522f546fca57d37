"""Tests of map files and grids (pfnav.maps)."""
