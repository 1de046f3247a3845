"""PrusaSlicer as the body engine: the body mesh, its config, its run and its G-code read back."""
