"""Planning: object selection, primitives (Push, Slide, Pick), grasps, reward, action choice."""
