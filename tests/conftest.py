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
