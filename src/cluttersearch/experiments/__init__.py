"""Experiments: the episode loop (campaigns and statistics come later)."""
