"""Frozen data passed between the pipeline's stages."""
