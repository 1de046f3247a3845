"""Tests of `tpslice.model`."""
