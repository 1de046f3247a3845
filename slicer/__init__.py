"""tpslice: G-code for 3D-printed objects with capacitive touchpoints, for the Snapmaker J1S."""

__version__ = "0.1.0"
