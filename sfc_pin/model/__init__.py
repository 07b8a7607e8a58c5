"""What the user describes: robots (URDF loading, joints, dynamics terms), their
friction, perturbed copies of them, and desired trajectories.
"""

__all__ = [
    "cartesian", "friction", "friction_file", "loading", "mismatch", "robot", "trajectory",
    "urdf_checks", "waypoints"
]
