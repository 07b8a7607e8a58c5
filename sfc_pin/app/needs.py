"""What a command imports with stops held: its ``NEEDS``, its options' (docs/command-line.md)."""

from __future__ import annotations

import argparse

__all__ = ["DRAWING", "OPTION_NEEDS", "RUNNING", "needs"]

#: What drawing a figure imports, what matplotlib loads only when it draws and saves included.
DRAWING = ("sfc_pin.viz.plots", "matplotlib", "matplotlib.pyplot",
           "matplotlib.backends.backend_agg", "contourpy", "PIL.BmpImagePlugin",
           "PIL.GifImagePlugin", "PIL.JpegImagePlugin", "PIL.PngImagePlugin",
           "PIL.PpmImagePlugin")
#: What a run imports on its first call: robots by name, the default design's solvers, BLAS.
RUNNING = ("example_robot_data", "scipy.optimize", "threadpoolctl")

#: Modules an option calls for when it is given (an option name, or ``name=value``).
OPTION_NEEDS: dict[str, tuple[str, ...]] = {
    "plot": DRAWING,
    "meshcat": ("sfc_pin.viz.viewer", "meshcat", "trimesh"),
    "html": ("sfc_pin.viz.viewer", "meshcat", "trimesh"),
    "plant=mujoco": ("sfc_pin.simulation.mujoco_plant", "mujoco"),
    "waypoints": ("sfc_pin.model.waypoints", "ruckig"),
    "cartesian": ("sfc_pin.model.cartesian", "pink", "qpsolvers"),
    "engine=dask": ("distributed",),
    "scheduler": ("distributed",),
}


def needs(args: argparse.Namespace) -> list[str]:
    """The modules the command ``args`` will import: its ``needs`` and :data:`OPTION_NEEDS`'."""
    given = vars(args)
    modules = list(given.get("needs", ()))
    for option, names in OPTION_NEEDS.items():
        name, _, value = option.partition("=")
        if given.get(name) not in (None, False, "") and (not value or given[name] == value):
            modules.extend(names)
    return modules
