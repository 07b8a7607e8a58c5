"""The tracking laws, the default fuzzy design for any robot, and the laws by name."""

__all__ = ["adaptive", "allocation", "baselines", "design", "friction_compensation", "laws",
           "noise", "parameter_estimate", "payload_terms", "registry", "start_blend"]
