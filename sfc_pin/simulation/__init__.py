"""The closed loop (plants, sensors, simulator, result): reads control and model, not app or viz."""

__all__ = ["actuation", "budget", "crosscheck", "extra_friction", "imperfections", "mujoco_plant",
           "native_plant", "payload_schedule", "plant", "plants", "recovery", "result", "sensing",
           "simulator"]
