"""The files of an identification, written all or none (:class:`sfc_pin.outputs.OutputSet`):
``identified.urdf``, ``excitation.csv`` (when an excitation was designed: data taken on a
truth), ``torques.png`` and ``report.json`` in one folder."""

from __future__ import annotations

import os
from pathlib import Path

from sfc_pin.errors import OutputError
from sfc_pin.identify.excitation import write_excitation_csv
from sfc_pin.identify.pipeline import Identification
from sfc_pin.identify.report import report
from sfc_pin.identify.urdf import write_urdf
from sfc_pin.outputs import OutputSet

__all__ = ["FILES", "output_set", "write_files"]

#: The files written in the output folder.
FILES = ("identified.urdf", "excitation.csv", "torques.png", "report.json")


def output_set(folder: str | os.PathLike[str], *, plot: bool = True,
               excitation: bool = True) -> OutputSet:
    """The output set of ``folder`` (created at commit when missing), every target checked
    now: a folder that is a file is refused with OutputError. ``plot``: with
    ``torques.png``; ``excitation``: with ``excitation.csv``."""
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
    """Stage every file of ``result`` in ``out`` (made by :func:`output_set`, with
    ``excitation`` when ``result`` has one) and commit."""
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
