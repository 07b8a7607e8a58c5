"""The package as a user installs it: a wheel built from the repository, installed into a
fresh virtual environment, runs the paper's experiment and tracks the arm from any folder
(the arm's URDF and friction file travel inside the package).

The fresh environment is given the wheel alone (``--no-deps``) and sees the dependencies
this test environment already holds (a ``.pth`` file naming its site-packages folders, whose
own ``.pth`` files, among them the repository's editable install, are not read): unpacking
Pinocchio, example-robot-data, NumPy and SciPy again was most of the module's time. Each
dependency the wheel declares is then looked up from the fresh environment."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A wheel of the repository, built by pip as ``pip wheel .`` does."""
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(out),
                    str(ROOT)], check=True, capture_output=True, env=_user_environment())
    (found,) = out.glob("sfc_pin-*.whl")
    return found


def test_wheel_holds_the_arm(wheel: Path) -> None:
    """The wheel carries the arm's URDF and friction sidecar, byte for byte the top-level
    urdf/ files, and not a link."""
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        for name in ("cicese_arm2.urdf", "cicese_arm2.friction.toml"):
            member = f"sfc_pin/data/urdf/{name}"
            assert member in names
            assert zf.read(member) == (ROOT / "urdf" / name).read_bytes()


@pytest.fixture(scope="module")
def installed(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh virtual environment (without pip: this environment's pip installs into it)
    with the wheel installed and its dependencies seen from this environment's
    site-packages; ``pip check`` finds each dependency the wheel declares."""
    env_dir = tmp_path_factory.mktemp("venv")
    venv.create(env_dir, with_pip=False)
    python = env_dir / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; "
                           "print(sysconfig.get_paths()['purelib'])"], check=True,
                          capture_output=True, text=True, env=_user_environment())
    (Path(site.stdout.strip()) / "sfc_pin_test_dependencies.pth").write_text(
        "".join(f"{folder}\n" for folder in _dependency_folders()))
    pip = [sys.executable, "-m", "pip", "--python", str(python)]
    subprocess.run([*pip, "install", "-q", "--no-deps", str(wheel)], check=True,
                   capture_output=True, env=_user_environment())
    _check_dependencies(wheel, python)
    return env_dir


def _check_dependencies(wheel: Path, python: Path) -> None:
    """Each dependency the wheel declares (its extras aside) is found by the fresh
    environment's Python at a version the wheel accepts."""
    from packaging.requirements import Requirement

    with zipfile.ZipFile(wheel) as zf:
        (metadata,) = [n for n in zf.namelist() if n.endswith(".dist-info/METADATA")]
        lines = zf.read(metadata).decode().splitlines()
    needed = [Requirement(line.split(":", 1)[1].strip()) for line in lines
              if line.startswith("Requires-Dist:")]
    needed = [r for r in needed if r.marker is None or r.marker.evaluate({"extra": ""})]
    assert {r.name for r in needed} >= {"pin", "numpy", "scipy"}
    code = ("import importlib.metadata as m, json, sys; "
            "print(json.dumps({n: m.version(n) for n in sys.argv[1:]}))")
    found = json.loads(subprocess.run([str(python), "-c", code, *(r.name for r in needed)],
                                      check=True, capture_output=True, text=True,
                                      env=_user_environment()).stdout)
    for r in needed:
        assert r.specifier.contains(found[r.name], prereleases=True), (r, found[r.name])


def _dependency_folders() -> list[str]:
    """This environment's site-packages folders (Pinocchio's ``cmeel.prefix`` one among
    them), where the wheel's dependencies are installed (the repository itself is not one:
    its editable install is a ``.pth`` file there, which the fresh environment does not
    read)."""
    return [p for p in sys.path if p.endswith("site-packages") and Path(p).is_dir()]


def _user_environment() -> dict[str, str]:
    """This environment less what points Python at the repository or at the test's own
    virtual environment (a user's shell has neither)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MPLBACKEND"] = "Agg"
    return env


def _run(env_dir: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(env_dir / "bin" / "sfc-pin"), *args], cwd=cwd,
                          env=_user_environment(), capture_output=True, text=True,
                          timeout=600)


def test_installed_package_is_the_wheel(installed: Path, tmp_path: Path) -> None:
    """The fresh environment imports sfc_pin from its own site-packages, and the arm's
    URDF path lies inside the installed package."""
    code = ("import sfc_pin, sfc_pin.model.loading as L; print(sfc_pin.__file__); "
            "print(L.ARM_URDF); print(L.ARM_URDF.is_file())")
    out = subprocess.run([str(installed / "bin" / "python"), "-c", code], cwd=tmp_path,
                         env=_user_environment(), capture_output=True, text=True,
                         check=True).stdout.split("\n")
    assert Path(out[0]).is_relative_to(installed)
    assert Path(out[1]).is_relative_to(installed)
    assert out[2] == "True"


def test_installed_reproduce_and_track_from_any_folder(installed: Path,
                                                       tmp_path: Path) -> None:
    """``sfc-pin reproduce`` and ``sfc-pin track cicese_arm2`` run from a folder that is
    not the repository; the JSON is the two controllers' summary."""
    proc = _run(installed, tmp_path, "reproduce", "--duration", "1", "--no-plots",
                "--json", "x.json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "x.json").read_text())
    assert {"sfc", "ctc"} <= set(summary)
    proc = _run(installed, tmp_path, "track", "cicese_arm2", "--duration", "0.5")
    assert proc.returncode == 0, proc.stderr
    assert "shoulder" in proc.stdout and "elbow" in proc.stdout
