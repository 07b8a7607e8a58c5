"""Shared fixtures: the paper's arm and paths."""

from __future__ import annotations

from pathlib import Path

import pytest

import sfc_pin

ROOT = Path(__file__).resolve().parents[1]
ARM_URDF = ROOT / "urdf" / "cicese_arm2.urdf"


@pytest.fixture(scope="session")
def arm() -> sfc_pin.Robot:
    """The CICESE two-link arm loaded from the repository's URDF."""
    return sfc_pin.load_robot(ARM_URDF)


def require(module: str):
    """Import an optional test dependency: skip without it on a developer's machine, fail
    under CI (``CI=true``), where the test extra installs everything."""
    import importlib
    import os

    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        return importlib.import_module(module)
    return pytest.importorskip(module)
