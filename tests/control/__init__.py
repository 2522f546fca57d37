"""Tests of feedback laws and closed-loop simulation (pfnav.control)."""
