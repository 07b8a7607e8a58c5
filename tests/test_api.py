"""The public API: the names users and later code rely on, and a light import."""

from __future__ import annotations

import importlib
import pkgutil
import subprocess
import sys

import pytest

import sfc_pin
from sfc_pin import errors
from sfc_pin.stops import handled_stops, held_stops

MODULES = sorted(m.name for m in pkgutil.walk_packages(sfc_pin.__path__, "sfc_pin.")
                 if not m.name.endswith("__main__") and m.name != "sfc_pin._kernels")


def test_public_names_exist_and_include_the_core_api():
    """Every name of __all__ exists and is the object of its home module; the front holds
    the core of the API and at most 30 names."""
    assert all(hasattr(sfc_pin, name) for name in sfc_pin.__all__)
    assert len(sfc_pin.__all__) <= 30
    assert sfc_pin.__all__ == sorted(sfc_pin.__all__)
    for name in ("load_robot", "SectorialFuzzyBank", "SFCTrackingController",
                 "ComputedTorqueController", "simulate", "SimulationSettings",
                 "SimulationResult", "PinocchioPlant", "paper_trajectory", "make_controller",
                 "make_plant", "RunSpec", "execute", "SfcPinError"):
        assert name in sfc_pin.__all__, name
    assert callable(sfc_pin.SectorialFuzzyBank.paper)
    assert sfc_pin.__version__
    from sfc_pin.simulation.simulator import simulate

    assert sfc_pin.simulate is simulate


def test_an_unknown_top_level_name_is_an_attribute_error():
    """A name the front does not have raises AttributeError naming it (no silent None)."""
    with pytest.raises(AttributeError, match="no attribute 'Friction'"):
        sfc_pin.Friction  # noqa: B018 - the look-up is the test


@pytest.mark.parametrize("module", MODULES)
def test_every_module_names_its_public_api(module):
    """Each module has an __all__ whose names all exist (optional extras aside)."""
    try:
        mod = importlib.import_module(module)
    except errors.MissingDependencyError:
        pytest.skip(f"{module} needs an optional extra")
    if module == "sfc_pin.app.entry":  # its import holds the stop signals until the first
        with held_stops():  # blocks of a command end, as the console script's would
            pass
        with handled_stops():
            pass
    assert hasattr(mod, "__all__"), module
    missing = [n for n in mod.__all__ if not hasattr(mod, n)
               and importlib.util.find_spec(f"{module}.{n}") is None]
    assert not missing, missing


#: The package's exceptions and the builtin each one derives from (besides SfcPinError).
ERRORS = {
    "SfcPinError": Exception,
    "SettingsError": ValueError,
    "RobotError": ValueError,
    "UnknownNameError": LookupError,
    "FrameNotFound": LookupError,
    "RobotFileNotFoundError": FileNotFoundError,
    "SimulationError": RuntimeError,
    "OutputError": OSError,
    "MissingDependencyError": ImportError,
}


def _error_classes() -> list[type]:
    """The exception classes sfc_pin.errors defines (each once, whatever its aliases)."""
    found = {id(obj): obj for obj in vars(errors).values()
             if isinstance(obj, type) and issubclass(obj, BaseException)
             and obj.__module__ == errors.__name__}
    return sorted(found.values(), key=lambda cls: cls.__name__)


def test_the_package_has_about_ten_public_errors_each_with_a_builtin():
    """sfc_pin.errors defines the classes of ERRORS and no other, each exported from
    sfc_pin.errors (the root alone from sfc_pin), each an SfcPinError and a builtin other
    than Exception."""
    classes = _error_classes()
    assert sorted(cls.__name__ for cls in classes) == sorted(ERRORS)
    aliases = [name for name, obj in vars(errors).items() if obj in classes
               and name != obj.__name__]
    assert not aliases, aliases
    assert len(classes) <= 15
    public = {n for n in sfc_pin.__all__ if n.endswith("Error")}
    assert public == {"SfcPinError"} and set(ERRORS) == set(errors.__all__)
    assert sfc_pin.SfcPinError is errors.SfcPinError
    for cls in classes:
        if cls is errors.SfcPinError:
            continue
        assert issubclass(cls, errors.SfcPinError), cls
        builtin = ERRORS[cls.__name__]
        assert issubclass(cls, builtin) and builtin is not Exception, cls
        assert [b for b in cls.__mro__ if b.__module__ == "builtins"
                and b not in (Exception, BaseException, object)], cls


@pytest.mark.parametrize("name", sorted(ERRORS))
def test_every_error_carries_field_and_value_and_prints_its_message(name):
    """Each error has field and value (None unless given) and no __str__ of its own: its
    str() is its one-line message, unquoted (LookupError, OSError and ImportError print one
    argument as it is; only KeyError would quote it)."""
    cls = getattr(errors, name)
    assert not any("__str__" in vars(c) for c in cls.__mro__
                   if c.__module__ == errors.__name__), cls
    if cls is errors.RobotFileNotFoundError:
        err = cls("/no/such.urdf", "robot file")
        assert str(err) == "robot file not found: /no/such.urdf"
        assert err.value == err.path == "/no/such.urdf" and err.field is None
        return
    if cls is errors.FrameNotFound:
        err = cls("hand", ["base", "tool"], robot="arm", what="payload frame")
        assert str(err) == "payload frame 'hand' not found on robot 'arm'; frames are: base, tool"
        assert (err.field, err.value, err.frames, err.robot) == (
            "frame", "hand", ["base", "tool"], "arm")
        assert isinstance(err, errors.UnknownNameError) and err.known == err.frames
        return
    if cls is errors.MissingDependencyError:
        err = cls("meshcat", "viz")
        assert str(err) == "meshcat is required for this feature; install it with " \
                           "`pip install 'sfc_pin[viz]'`"
        assert (err.field, err.value, err.package, err.extra) == (None, None, "meshcat", "viz")
        return
    bare = cls("robot 'x': a message")
    assert (bare.field, bare.value) == (None, None)
    err = cls("robot 'x': a message", field="f", value=[1, 2])
    assert str(err) == "robot 'x': a message" and err.args == ("robot 'x': a message",)
    assert (err.field, err.value) == ("f", [1, 2])


def test_errors_keep_their_own_attributes():
    """The attributes beyond field and value: known names, the joint a setting belongs to
    (a partition's), the joints of a singular inertia matrix, where a simulation stopped."""
    err = errors.UnknownNameError("unknown robot 'x'", field="robot", value="x",
                                  known=("a", "b"))
    assert err.known == ["a", "b"] and isinstance(err, LookupError)
    assert str(err) == "unknown robot 'x'"
    part = errors.SettingsError("field 'rules': bad", joint="j", field="rules", value=3)
    assert str(part) == "joint 'j': field 'rules': bad" and part.joint == "j"
    assert (part.field, part.value, part.args) == ("rules", 3, ("joint 'j': field 'rules': bad",))
    assert errors.SettingsError("dt: bad").joint is None
    robot = errors.RobotError("singular", field="inertia", value=["a", "b"])
    assert robot.joints == ["a", "b"] and errors.RobotError("no URDF").joints == []
    sim = errors.SimulationError("diverged", 1.5, "elbow", result=None)
    assert (sim.time, sim.joint, sim.result, sim.field) == (1.5, "elbow", None, None)
    out = errors.OutputError("cannot write /x: a folder", field="out", value="/x")
    assert str(out) == "cannot write /x: a folder" and out.errno is None


def test_errors_subclass_the_matching_builtins():
    """Package errors are SfcPinError and the builtin a caller would catch."""
    assert issubclass(errors.RobotFileNotFoundError, FileNotFoundError)
    assert issubclass(errors.UnknownNameError, LookupError)
    assert not issubclass(errors.UnknownNameError, KeyError)  # KeyError quotes its message
    for err in (errors.RobotError, errors.SettingsError):
        assert issubclass(err, ValueError) and issubclass(err, sfc_pin.SfcPinError)
    assert not issubclass(errors.SettingsError, MemoryError)
    assert issubclass(errors.MissingDependencyError, ImportError)
    assert issubclass(errors.OutputError, OSError)
    assert issubclass(errors.SimulationError, RuntimeError)


def test_import_is_light():
    """`import sfc_pin` loads no optional or heavy package: matplotlib, meshcat, scipy,
    the robot data, MuJoCo, Dask, tqdm, simpful, the motion libraries, not even NumPy and
    Pinocchio (its names load on first use)."""
    code = ("import sys, sfc_pin; print(sorted(m for m in ('matplotlib', 'meshcat', 'scipy', "
            "'example_robot_data', 'yourdfpy', 'mujoco', 'dask', 'tqdm', 'simpful', 'ruckig', "
            "'pink', 'qpsolvers', 'numpy', 'pinocchio') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.slow  # a new interpreter importing every module
def test_importing_any_module_leaves_the_signals_alone():
    """No module changes a signal's handler when imported (the process importing it keeps
    its Ctrl-C); checked in a fresh interpreter that imports every module but the console
    script's entry point (``sfc_pin.app.entry``, which holds them on purpose, see
    tests/test_early_stops.py)."""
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
    modules = [m for m in MODULES if m != "sfc_pin.app.entry"]
    proc = subprocess.run([sys.executable, "-c", code, *modules], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
