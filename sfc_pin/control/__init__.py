"""The tracking laws (eq. (2) and the computed-torque baselines), the default fuzzy
design for any robot, and the laws by name. Reads fuzzy and model, never simulation.
"""

__all__ = [
    "adaptive", "allocation", "baselines", "design", "friction_compensation", "laws", "noise",
    "parameter_estimate", "payload_terms", "registry", "start_blend"
]
