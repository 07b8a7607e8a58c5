"""An identification's figure: held-out torques, measured and predicted (imports matplotlib)."""

from __future__ import annotations

import os

from sfc_pin.identify.pipeline import Identification
from sfc_pin.viz.plots import pyplot, save_figure

__all__ = ["plot_torques"]


def plot_torques(result: Identification, path: str | os.PathLike[str]) -> None:
    """Write a PNG of each joint's measured and predicted held-out torques [N m] over time [s]."""
    plt = pyplot()
    v = result.validation
    nv = result.robot.nv
    fig, axes = plt.subplots(nv, 1, figsize=(9, 1.8 * nv + 0.8), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        name = result.layout.joints[i]
        ax.plot(v.t, v.measured[:, i], color="0.3", lw=1.6, label="measured")
        ax.plot(v.t, v.nominal[:, i], color="tab:red", lw=0.9, ls="--",
                label=f"URDF (RMS {v.nominal_rms_torque[i]:.3g})")
        ax.plot(v.t, v.predicted[:, i], color="tab:blue", lw=0.9,
                label=f"identified (RMS {v.rms_torque[i]:.3g})")
        ax.set_ylabel(f"{name} [N m]")
        ax.legend(loc="upper right", fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"{result.robot.name}: held-out torques, measured and predicted")
    fig.tight_layout()
    save_figure(fig, path)
