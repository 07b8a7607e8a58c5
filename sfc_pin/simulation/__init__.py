"""The closed loop: the plant interface and its implementations, sensors, the
simulator and its result. Reads control and model; nothing here reads app or viz.
"""

__all__ = [
    "actuation", "budget", "crosscheck", "imperfections", "mujoco_plant", "native_plant",
    "payload_schedule", "plant", "plants", "recovery", "result", "sensing", "simulator"
]
