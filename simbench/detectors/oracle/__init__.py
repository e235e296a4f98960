"""Privileged oracle: grasps planned on the true meshes and poses (an upper bound)."""
