"""The closed loop: the plant interface and its implementations, sensors, the
simulator and its result. Reads control and model; nothing here reads app or viz.
"""

__all__ = [
    "crosscheck", "imperfections", "native_plant", "plant", "plants", "result", "sensing",
    "simulator"
]
