"""Loading a robot has no effect outside its result: file descriptor 2 is left alone (other
threads' output, e.g. a Dask worker's log, gets through), the URDF is read and parsed once,
nothing is printed, and the Robot it returns cannot be modified."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import sfc_pin
import sfc_pin.model.loading

from .conftest import ARM_URDF

#: Robots loaded by the stderr tests: the paper's arm (by name and by path), a gripper arm
#: with meshes and an SRDF posture, continuous joints, floating bases welded.
ROBOTS = [("cicese_arm2", False), (str(ARM_URDF), False), ("panda", False), ("ur5", False),
          ("double_pendulum_continuous", False), ("solo8", True), ("talos", True)]


def _run(code: str, *args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter, its stdout and stderr captured."""
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code), *args],
                          capture_output=True, text=True, timeout=timeout)


_THREAD_WRITES = """
    import json, os, sys, threading
    import pinocchio as pin
    import sfc_pin

    robots = json.loads(sys.argv[1])
    fd2 = os.fstat(2)
    touched = []
    real_dup, real_dup2 = os.dup, os.dup2
    def dup(fd, *a, **k):
        touched.append(["dup", fd])
        return real_dup(fd, *a, **k)
    def dup2(fd, fd2, *a, **k):
        touched.append(["dup2", fd, fd2])
        return real_dup2(fd, fd2, *a, **k)
    os.dup, os.dup2 = dup, dup2

    # A logging thread: writes a line on fd 2 each time the loader enters Pinocchio (the
    # loader waits for it), and more lines continuously while robots load.
    asked, written, stop = threading.Event(), threading.Event(), threading.Event()
    count = [0]
    def write():
        os.write(2, f"thread line {count[0]}\\n".encode())
        count[0] += 1
    def logger():
        while not stop.is_set():
            if asked.wait(0.002):
                asked.clear()
                write()
                written.set()
            else:
                write()
    calls = [0]
    def wrapped(real):
        def call(*a, **k):
            calls[0] += 1
            written.clear()
            asked.set()
            written.wait(10)
            return real(*a, **k)
        return call
    for name in dir(pin):
        if name.startswith("build") and callable(getattr(pin, name)):
            setattr(pin, name, wrapped(getattr(pin, name)))
    thread = threading.Thread(target=logger)
    thread.start()
    try:
        for source, weld in robots:
            sfc_pin.load_robot(source, fixed_base=weld)
    finally:
        stop.set()
        thread.join()
    after = os.fstat(2)
    print(json.dumps({"lines": count[0], "calls": calls[0], "touched": touched,
                      "same_fd2": [fd2.st_dev, fd2.st_ino] == [after.st_dev, after.st_ino]}))
"""


def test_another_threads_stderr_gets_through_a_load():
    """A thread writing on file descriptor 2 while robots load (each time the loader calls
    into Pinocchio, and continuously) gets every line through: the loader neither
    duplicates nor redirects fd 2 (a process-wide redirection would swallow the lines of
    every thread, a Dask worker's log among them)."""
    proc = _run(_THREAD_WRITES, json.dumps(ROBOTS[:3]))
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["calls"] >= 3 * 3  # model, visual, collision of each robot at least
    assert report["touched"] == [] and report["same_fd2"]
    lines = proc.stderr.splitlines()
    assert lines == [f"thread line {k}" for k in range(report["lines"])], proc.stderr[-2000:]


def test_robot_cannot_be_modified(arm):
    """A Robot is frozen: no attribute can be reassigned or added (FrozenInstanceError), its
    reference posture is read-only; dataclasses.replace gives a new robot (what
    runs.prepare does to drop the geometry) with its own Pinocchio data."""
    for field in dataclasses.fields(arm):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(arm, field.name, getattr(arm, field.name))
    with pytest.raises(dataclasses.FrozenInstanceError):
        arm.extra = 1  # type: ignore[attr-defined]
    panda = sfc_pin.load_robot("panda")
    assert panda.reference is not None
    with pytest.raises(ValueError, match="read-only"):
        panda.reference[0] = 1.0
    bare = dataclasses.replace(panda, visual_model=None, collision_model=None)
    assert bare.visual_model is None and bare.collision_model is None
    assert bare.data is not panda.data and bare.joints == panda.joints
    assert np.array_equal(bare.reference, panda.reference)
    q = panda.configuration(panda.reference)
    assert np.array_equal(bare.mass_matrix(q), panda.mass_matrix(q))


def test_robot_keeps_no_reference_to_the_callers_array(arm):
    """The reference posture given to Robot is copied: the caller's array stays writable
    and later edits of it do not reach the robot."""
    posture = np.array([0.1, 0.2])
    robot = dataclasses.replace(arm, reference=posture)
    posture[0] = 5.0
    assert posture.flags.writeable and robot.reference is not None
    assert robot.reference[0] == 0.1


def test_visual_and_collision_share_one_mesh_loader(monkeypatch):
    """The visual and the collision build of one load are given the same Coal
    CachedMeshLoader (a mesh both name is parsed once), and the next load a new one (a
    program loading robots keeps no meshes of the last)."""
    import coal
    import pinocchio as pin

    seen = []
    build = pin.buildGeomFromUrdfString

    def record(*args, **kwargs):
        seen.append((args[2], kwargs.get("mesh_loader")))
        return build(*args, **kwargs)

    monkeypatch.setattr(pin, "buildGeomFromUrdfString", record)
    sfc_pin.load_robot("cicese_arm2")
    sfc_pin.load_robot("cicese_arm2")
    assert [kind for kind, _ in seen] == [pin.GeometryType.VISUAL,
                                          pin.GeometryType.COLLISION] * 2
    loaders = [loader for _, loader in seen]
    assert all(isinstance(loader, coal.CachedMeshLoader) for loader in loaders)
    assert loaders[0] is loaders[1] and loaders[2] is loaders[3]
    assert loaders[0] is not loaders[2]


_READS = """
    import json, os, sys
    import xml.etree.ElementTree as ET
    urdf = os.path.realpath(sys.argv[1])
    opens = []
    def audit(event, args):
        if event == "open" and isinstance(args[0], (str, bytes, os.PathLike)):
            try:
                if os.path.realpath(os.fsdecode(args[0])) == urdf:
                    opens.append(str(args[1]))
            except (TypeError, ValueError):
                pass
    import sfc_pin
    parses = [0]
    class Counting(ET.XMLParser):
        def __init__(self, *a, **k):
            parses[0] += 1
            super().__init__(*a, **k)
    ET.XMLParser = Counting
    sys.addaudithook(audit)
    robot = sfc_pin.load_robot(sys.argv[1])
    print(json.dumps({"opens": opens, "parses": parses[0], "nv": robot.nv,
                      "xml_libraries": [m for m in ("yourdfpy", "lxml.etree")
                                        if m in sys.modules]}))
"""


def test_the_urdf_is_read_and_parsed_once(tmp_path):
    """load_robot opens the URDF file once (any Python-level open, seen by an audit hook)
    and parses it once: one XML tree serves the checks, the mesh paths and Pinocchio's
    model and geometry (which are given its text, not the file), and no second XML
    library parses it again."""
    path = tmp_path / "arm.urdf"
    path.write_text(ARM_URDF.read_text())
    proc = _run(_READS, str(path))
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["nv"] == 2
    assert len(report["opens"]) == 1, report
    assert report["parses"] == 1, report
    assert report["xml_libraries"] == [], report


_LOADS = """
    import json, sys, warnings
    warnings.simplefilter("ignore")  # the loader's own warnings are not what is measured
    import sfc_pin
    for source, weld in json.loads(sys.argv[1]):
        sfc_pin.load_robot(source, fixed_base=weld)
    print("loaded")
"""


@pytest.mark.slow
def test_nothing_on_stderr_loading_the_packages_robots():
    """Loading the paper's arm and a set of example-robot-data robots prints nothing on
    standard error: neither urdfdom (Pinocchio's URDF parser, which writes its messages
    there) nor anything else."""
    proc = _run(_LOADS, json.dumps(ROBOTS))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "loaded"
    assert proc.stderr == ""


@pytest.mark.slow
def test_nothing_on_stderr_loading_every_example_robot():
    """Every example-robot-data robot with a URDF loads (welded when its base floats)
    without a line on standard error. Each mesh file is read once in the sweep (Pinocchio
    is given one Coal CachedMeshLoader in place of the one each load makes for its visual
    and collision builds, as a program loading many robots would): a message a mesh gives
    is still seen, at its first read, but the meshes the variants of one robot share are
    not parsed again, which was most of the sweep's time."""
    code = """
        import sys, warnings
        warnings.simplefilter("ignore")
        import coal
        import pinocchio as pin
        import sfc_pin
        loader, build = coal.CachedMeshLoader(), pin.buildGeomFromUrdfString
        def cached(*args, **kwargs):
            assert kwargs.get("mesh_loader") is not None  # the load's own, one per load
            kwargs["mesh_loader"] = loader
            return build(*args, **kwargs)
        pin.buildGeomFromUrdfString = cached
        from sfc_pin import errors
        from sfc_pin.model.loading import example_robot_names
        for name in example_robot_names():
            try:
                try:
                    sfc_pin.load_robot(name, lock_joints=())
                except errors.RobotError as exc:
                    if exc.field != "fixed_base":
                        raise
                    sfc_pin.load_robot(name, lock_joints=(), fixed_base=True)
            except errors.RobotError as exc:
                text = str(exc)
                print(name, "no-urdf" if "has no URDF file" in text else
                      "no-joint" if "no actuated joint" in text else "other")
    """
    proc = _run(code, timeout=1800)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    # the robots the sweep documents as not loadable (cassie: no URDF; hector, iris: no
    # actuated joint), and no other
    assert sorted(proc.stdout.split()) == sorted(
        "cassie no-urdf hector no-joint iris no-joint".split())
