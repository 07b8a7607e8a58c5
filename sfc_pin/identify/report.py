"""The JSON record of an identification: parameters, their spread, the fit and the held-out
validation (SI units; torques [N m] or [N])."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from sfc_pin.identify.pipeline import Identification

__all__ = ["report"]


def _links(result: Identification) -> dict[str, Any]:
    out = {}
    p = result.parameters
    for i, joint in enumerate(result.layout.joints):
        body = pin.Inertia.FromDynamicParameters(p[10 * i:10 * i + 10])
        out[joint] = {"mass_kg": float(body.mass), "com_m": np.asarray(body.lever).tolist(),
                      "inertia_about_com_kg_m2": np.asarray(body.inertia).tolist(),
                      "dynamic_parameters": p[10 * i:10 * i + 10].tolist()}
    return out


def report(result: Identification) -> dict[str, Any]:
    """The record ``report.json`` holds."""
    lay, p, fit = result.layout, result.parameters, result.fit
    index = {name: k for k, name in enumerate(result.base.names)}
    std = fit.std

    def joint_values(part: slice) -> dict[str, float]:
        return dict(zip(lay.joints, map(float, p[part]), strict=True))

    def joint_std(kind: str) -> dict[str, float | None]:
        out: dict[str, float | None] = {}
        for j in lay.joints:
            k = index.get(f"{j}.{kind}")
            out[j] = None if k is None else float(std[k])
        return out

    validation = result.validation
    record: dict[str, Any] = {
        "robot": result.robot.name, "joints": list(lay.joints),
        "units": {"torque": "N m (N on a prismatic joint)", "viscous": "N m s/rad",
                  "coulomb": "N m", "mass": "kg", "length": "m", "inertia": "kg m^2"},
        "parameters": {"links": _links(result), "viscous": joint_values(lay.viscous),
                       "coulomb": joint_values(lay.coulomb),
                       "offset": joint_values(lay.offset)},
        "standard_deviations": {"viscous": joint_std("viscous"),
                                "coulomb": joint_std("coulomb"),
                                "offset": joint_std("offset")},
        "base_parameters": {
            "count": result.base.count, "method": result.base.method,
            "rank_tolerance": result.base.tolerance, "names": list(result.base.names),
            "values": fit.beta.tolist(), "standard_deviations": std.tolist(),
            "consistent_values": result.base.of(p).tolist()},
        "fit": {"condition_number": fit.condition, "rows": fit.rows,
                "samples": result.samples, "duration_s": result.duration,
                "joint_residual_std": dict(zip(lay.joints, map(float, fit.joint_std),
                                               strict=True))},
        "physical_consistency": {
            "method": "log-Cholesky parameters of every body (pseudo-inertia positive "
                      "definite) by scipy.optimize.least_squares on the base parameters' "
                      "misfit, weighted by their inverse covariance, with a weak prior "
                      "toward the URDF",
            "base_residual": result.consistent.base_residual,
            "min_pseudo_inertia_eigenvalue": result.consistent.min_eigenvalue},
        "validation": {
            "held_out": "a second excitation (seed + 1)" if result.held_out is not None
            else "the validation log, or the last quarter of the log",
            "compared": "measured torques low-passed as the positions are, where the joint "
                        "slides",
            "rms_torque": dict(zip(lay.joints, map(float, validation.rms_torque),
                                   strict=True)),
            "nominal_rms_torque": dict(zip(lay.joints,
                                           map(float, validation.nominal_rms_torque),
                                           strict=True)),
            "relative_rms_torque": dict(zip(lay.joints,
                                            map(float, validation.relative_rms_torque),
                                            strict=True)),
            "nominal_relative_rms_torque": dict(zip(
                lay.joints, map(float, validation.nominal_relative_rms_torque),
                strict=True)),
            "unfiltered_rms_torque": dict(zip(
                lay.joints, map(float, validation.unfiltered_rms_torque), strict=True))},
        "seconds": result.seconds,
    }
    if result.excitation is not None:
        record["excitation"] = {**result.excitation.trajectory.to_dict(),
                                "condition_number": result.excitation.condition,
                                "peak_torque_share": result.excitation.peak_torque_share
                                .tolist()}
    errors = result.base_error()
    if errors is not None:
        record["truth"] = {"base_parameter_relative_error_max": float(errors.max()),
                           "base_parameter_relative_error": errors.tolist()}
    return record
