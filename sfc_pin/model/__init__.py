"""What the user describes: robots, their friction, perturbed copies, desired trajectories
(docs/models.md)."""

__all__ = [
    "cartesian", "friction", "friction_file", "loading", "mismatch", "robot", "trajectory",
    "urdf_checks", "waypoints"
]
