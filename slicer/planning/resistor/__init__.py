"""The resistor planner: serpentine conductors threaded through conduits and cut to target."""
