"""Tests of `tpslice.gcode`."""
