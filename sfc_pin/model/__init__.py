"""Robots, their friction, perturbed copies and desired trajectories (docs/models.md)."""

__all__ = ["cartesian", "frames", "friction", "friction_file", "loading", "mismatch",
           "mujoco_model", "robot", "trajectory", "urdf_checks", "waypoints"]
