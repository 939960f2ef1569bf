"""Mapping: the voxel belief, ray-casting kernels, occlusion shadows."""
