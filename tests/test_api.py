"""The public API: the names users and later code rely on, and a light import."""

from __future__ import annotations

import subprocess
import sys

import sfc_pin


def test_public_names_exist_and_include_the_core_api():
    """Every name of __all__ exists; the five core names of the API are public."""
    assert all(hasattr(sfc_pin, name) for name in sfc_pin.__all__)
    for name in ("load_robot", "SectorialFuzzyBank", "SFCTrackingController",
                 "ComputedTorqueController"):
        assert name in sfc_pin.__all__
    assert callable(sfc_pin.SectorialFuzzyBank.paper)
    assert sfc_pin.__version__


def test_errors_subclass_the_matching_builtins():
    """Package errors are SfcPinError and the builtin a caller would catch."""
    assert issubclass(sfc_pin.RobotFileNotFoundError, FileNotFoundError)
    assert issubclass(sfc_pin.UnknownRobotError, LookupError)
    assert issubclass(sfc_pin.UnknownJointError, LookupError)
    for err in (sfc_pin.UrdfError, sfc_pin.PartitionError, sfc_pin.TrajectoryError,
                sfc_pin.SettingsError, sfc_pin.FloatingBaseError, sfc_pin.ConfigError):
        assert issubclass(err, ValueError) and issubclass(err, sfc_pin.SfcPinError)
    assert issubclass(sfc_pin.MissingDependencyError, ImportError)


def test_import_is_light():
    """`import sfc_pin` loads neither matplotlib, meshcat, scipy nor the robot data."""
    code = ("import sys, sfc_pin; print(sorted(m for m in ('matplotlib', 'meshcat', 'scipy', "
            "'example_robot_data', 'yourdfpy') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
