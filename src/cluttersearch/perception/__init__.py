"""Perception: segmenters (behind one interface) and the target colour classifier."""
