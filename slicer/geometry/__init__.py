"""Geometry shared by the stages: area fills, voxel grids, polylines."""
