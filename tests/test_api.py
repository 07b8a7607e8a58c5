"""The public API: the names users and later code rely on, and a light import."""

from __future__ import annotations

import importlib
import pkgutil
import subprocess
import sys

import pytest

import sfc_pin
from sfc_pin import errors

MODULES = sorted(m.name for m in pkgutil.walk_packages(sfc_pin.__path__, "sfc_pin.")
                 if not m.name.endswith("__main__") and m.name != "sfc_pin._kernels")


def test_public_names_exist_and_include_the_core_api():
    """Every name of __all__ exists; the five core names of the API are public."""
    assert all(hasattr(sfc_pin, name) for name in sfc_pin.__all__)
    for name in ("load_robot", "SectorialFuzzyBank", "SFCTrackingController",
                 "ComputedTorqueController"):
        assert name in sfc_pin.__all__
    assert callable(sfc_pin.SectorialFuzzyBank.paper)
    assert sfc_pin.__version__
    for name in ("simulate", "SimulationSettings", "SimulationResult", "Plant",
                 "PinocchioPlant", "Friction", "EncoderSensor", "IdealSensor",
                 "with_payload", "with_scaled_masses", "paper_trajectory", "CsvTrajectory",
                 "make_controller", "make_plant", "default_motion"):
        assert name in sfc_pin.__all__, name


@pytest.mark.parametrize("module", MODULES)
def test_every_module_names_its_public_api(module):
    """Each module has an __all__ whose names all exist (optional extras aside)."""
    try:
        mod = importlib.import_module(module)
    except sfc_pin.MissingDependencyError:
        pytest.skip(f"{module} needs an optional extra")
    assert hasattr(mod, "__all__"), module
    missing = [n for n in mod.__all__ if not hasattr(mod, n)
               and importlib.util.find_spec(f"{module}.{n}") is None]
    assert not missing, missing


def test_every_package_error_is_public_and_carries_a_builtin():
    """Every exception class in sfc_pin.errors is exported from sfc_pin and subclasses both
    SfcPinError and a builtin exception other than Exception."""
    classes = [getattr(errors, n) for n in dir(errors)
               if isinstance(getattr(errors, n), type) and issubclass(getattr(errors, n),
                                                                       Exception)
               and getattr(errors, n).__module__ == errors.__name__]
    assert len(classes) >= 20
    for cls in classes:
        assert cls.__name__ in sfc_pin.__all__ and cls.__name__ in errors.__all__
        if cls is not errors.SfcPinError:
            assert issubclass(cls, errors.SfcPinError)
            builtin = [b for b in cls.__mro__ if b.__module__ == "builtins"
                       and b not in (Exception, BaseException, object)]
            assert builtin, cls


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
    """`import sfc_pin` loads no optional or heavy package: matplotlib, meshcat, scipy,
    the robot data, MuJoCo, Dask, tqdm, simpful, the motion libraries."""
    code = ("import sys, sfc_pin; print(sorted(m for m in ('matplotlib', 'meshcat', 'scipy', "
            "'example_robot_data', 'yourdfpy', 'mujoco', 'dask', 'tqdm', 'simpful', 'ruckig', "
            "'pink', 'qpsolvers') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_importing_any_module_leaves_the_signals_alone():
    """No module changes a signal's handler when imported (the process importing it keeps
    its Ctrl-C); checked in a fresh interpreter that imports every module."""
    code = ("import importlib, signal, sys\n"
            "sigs = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGPIPE)\n"
            "before = [signal.getsignal(s) for s in sigs]\n"
            "for name in sys.argv[1:]:\n"
            "    try:\n"
            "        importlib.import_module(name)\n"
            "    except ImportError:\n"
            "        pass\n"
            "    after = [signal.getsignal(s) for s in sigs]\n"
            "    assert after == before, (name, after)\n")
    proc = subprocess.run([sys.executable, "-c", code, *MODULES], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
