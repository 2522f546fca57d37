"""Experiments beyond the generic pipeline (one module per experiment)."""
