"""Camera model: intrinsics, extrinsics, rendering (MuJoCo or ray-cast), depth noise."""
