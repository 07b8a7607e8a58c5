"""The files of an identification in one folder, all or none: ``identified.urdf``,
``excitation.csv`` (data on a truth), ``torques.png``, ``report.json`` (SI units)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from sfc_pin.errors import OutputError
from sfc_pin.identify.excitation import write_excitation_csv
from sfc_pin.identify.pipeline import Identification
from sfc_pin.identify.urdf import write_urdf
from sfc_pin.outputs import OutputSet

__all__ = ["FILES", "output_set", "report", "write_files"]

FILES = ("identified.urdf", "excitation.csv", "torques.png", "report.json")  #: The folder's files.


def output_set(folder: str | os.PathLike[str], *, plot: bool = True,
               excitation: bool = True) -> OutputSet:
    """The output set of ``folder`` (created at commit), every target checked now (OutputError
    for a file); ``plot``: with ``torques.png``, ``excitation``: with ``excitation.csv``."""
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise OutputError(f"--out: {os.fspath(folder)} is not a folder", field="--out",
                          value=os.fspath(folder))
    out = OutputSet()
    left_out = {"torques.png": not plot, "excitation.csv": not excitation}
    for name in FILES:
        if not left_out.get(name):
            out.add(path / name, field=f"--out {name}", make_parents=True)
    return out


def write_files(result: Identification, out: OutputSet, folder: str | os.PathLike[str], *,
                plot: bool = True) -> None:
    """Stage every file of ``result`` in ``out`` (from :func:`output_set`) and commit."""
    path = Path(folder)
    with out:
        out.write_with(path / "identified.urdf",
                       lambda tmp: write_urdf(result.robot, result.parameters, tmp))
        if result.excitation is not None:
            trajectory = result.excitation.trajectory
            out.write_with(path / "excitation.csv", lambda tmp: write_excitation_csv(
                trajectory, result.robot, result.duration, tmp))
        if plot:
            from sfc_pin.identify.plot import plot_torques
            out.write_with(path / "torques.png", lambda tmp: plot_torques(result, tmp))
        out.write_json(path / "report.json", report(result))


def report(result: Identification) -> dict[str, Any]:
    """The record ``report.json`` holds."""
    lay, p, fit = result.layout, result.parameters, result.fit
    index = {name: k for k, name in enumerate(result.base.names)}
    std = fit.std
    links = {}
    for i, joint in enumerate(lay.joints):
        body = pin.Inertia.FromDynamicParameters(p[10 * i:10 * i + 10])
        links[joint] = {"mass_kg": float(body.mass), "com_m": np.asarray(body.lever).tolist(),
                        "inertia_about_com_kg_m2": np.asarray(body.inertia).tolist(),
                        "dynamic_parameters": p[10 * i:10 * i + 10].tolist()}

    def per_joint(values: np.ndarray) -> dict[str, float]:
        return dict(zip(lay.joints, map(float, values), strict=True))

    def joint_std(kind: str) -> dict[str, float | None]:
        keys = {j: index.get(f"{j}.{kind}") for j in lay.joints}
        return {j: None if k is None else float(std[k]) for j, k in keys.items()}

    validation = result.validation
    record: dict[str, Any] = {
        "robot": result.robot.name, "joints": list(lay.joints),
        "units": {"torque": "N m (N on a prismatic joint)", "viscous": "N m s/rad",
                  "coulomb": "N m", "mass": "kg", "length": "m", "inertia": "kg m^2"},
        "parameters": {"links": links, "viscous": per_joint(p[lay.viscous]),
                       "coulomb": per_joint(p[lay.coulomb]), "offset": per_joint(p[lay.offset])},
        "standard_deviations": {kind: joint_std(kind) for kind in ("viscous", "coulomb", "offset")},
        "base_parameters": {
            "count": result.base.count, "method": result.base.method,
            "rank_tolerance": result.base.tolerance, "names": list(result.base.names),
            "values": fit.beta.tolist(), "standard_deviations": std.tolist(),
            "consistent_values": result.base.of(p).tolist()},
        "fit": {"condition_number": fit.condition, "rows": fit.rows, "samples": result.samples,
                "duration_s": result.duration, "joint_residual_std": per_joint(fit.joint_std)},
        "physical_consistency": {
            "method": "log-Cholesky parameters of every body (pseudo-inertia positive definite) "
                      "by scipy.optimize.least_squares on the base parameters' misfit, weighted by "
                      "their inverse covariance, with a weak prior toward the URDF",
            "base_residual": result.consistent.base_residual,
            "min_pseudo_inertia_eigenvalue": result.consistent.min_eigenvalue},
        "validation": {
            "held_out": "a second excitation (seed + 1)" if result.held_out is not None
            else "the validation log, or the last quarter of the log",
            "compared": "measured torques low-passed as the positions are, where the joint slides",
            **{name: per_joint(getattr(validation, name))
               for name in ("rms_torque", "nominal_rms_torque", "relative_rms_torque",
                            "nominal_relative_rms_torque", "unfiltered_rms_torque")}},
        "seconds": result.seconds,
    }
    if (excitation := result.excitation) is not None:
        record["excitation"] = {**excitation.trajectory.to_dict(),
                                "condition_number": excitation.condition,
                                "peak_torque_share": excitation.peak_torque_share.tolist()}
    errors = result.base_error()
    if errors is not None:
        record["truth"] = {"base_parameter_relative_error_max": float(errors.max()),
                           "base_parameter_relative_error": errors.tolist()}
    return record
