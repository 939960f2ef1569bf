"""Figures: the per-step overview (camera, depth, segmentation, belief top view)."""
