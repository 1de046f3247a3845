"""The body planner: walls, skins, infill, gap fill, prime towers and layer order."""
