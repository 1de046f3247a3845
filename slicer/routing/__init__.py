"""Routing: where the conduits run inside the model (voxels, graph, shortest paths)."""
