"""Independent electrical and printability check of a G-code file (``tpslice verify``)."""
