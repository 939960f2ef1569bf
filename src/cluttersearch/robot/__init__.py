"""The robot: its own MJCF model, kinematics, IK, collision spheres, motion planning."""
