"""The last readers of user files read through ``sfc_pin.files.read_input``: the ``--rerun``
JSON, the campaign TOML and the SHA-256 of a run's input files refuse a FIFO, a directory
and a device at once, with one line, instead of blocking or reading for ever."""

from __future__ import annotations

import os

import pytest

from sfc_pin.campaign.spec import load_campaign
from sfc_pin.errors import SettingsError
from sfc_pin.runs.inputs import file_entry, sha256

from .conftest import sfc_pin_cli

KINDS = {"fifo": "a FIFO", "folder": "a directory", "device": "a character device"}


@pytest.fixture
def special(tmp_path, request):
    """A FIFO (no writer) or a directory made in tmp_path, or ``/dev/zero`` (never written)."""
    name = request.param
    if name == "device":
        return "/dev/zero", KINDS[name]
    path = tmp_path / ("pipe" if name == "fifo" else "folder")
    if name == "fifo":
        os.mkfifo(path)
    else:
        path.mkdir()
    return str(path), KINDS[name]


def _one_error(proc, kind: str) -> None:
    """Exit status 2, nothing on stdout, one ``error:`` line saying what the path is."""
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert f"is {kind}, not a regular file" in lines[0], lines[0]


@pytest.mark.parametrize("special", list(KINDS), indirect=True)
def test_rerun_refuses_what_is_not_a_regular_file(special):
    """``track --rerun`` given a FIFO, a directory or /dev/zero: one error line, status 2."""
    path, kind = special
    _one_error(sfc_pin_cli("track", "--rerun", path), kind)


@pytest.mark.parametrize("special", list(KINDS), indirect=True)
def test_campaign_refuses_what_is_not_a_regular_file(special, tmp_path):
    """``sfc-pin campaign FILE`` given a FIFO, a directory or /dev/zero: one error line,
    status 2, and no output folder made."""
    path, kind = special
    out = tmp_path / "out"
    _one_error(sfc_pin_cli("campaign", path, "--out", str(out)), kind)
    assert not out.exists()


@pytest.mark.parametrize("special", list(KINDS), indirect=True)
def test_python_readers_raise_the_package_errors(special):
    """From Python: the campaign loader raises SettingsError, the hash SettingsError, each
    naming the path and what it is."""
    path, kind = special
    with pytest.raises(SettingsError, match=f"is {kind}, not a regular file; expected a "
                                            "campaign file"):
        load_campaign(path)
    with pytest.raises(SettingsError, match=f"is {kind}, not a regular file; expected a "
                                          "trajectory file"):
        sha256(path, "trajectory file")


def test_hash_of_a_regular_file_is_hashlib_s(tmp_path):
    """The hash of a regular file is hashlib's SHA-256 of its bytes (the empty file's being
    the well-known e3b0c442...)."""
    import hashlib

    empty = tmp_path / "empty.csv"
    empty.write_bytes(b"")
    assert sha256(empty) == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
    data = tmp_path / "data.csv"
    data.write_bytes(b"t,a\n0,1\n" * 1000)
    assert file_entry(data) == {"path": str(data),
                                "sha256": hashlib.sha256(data.read_bytes()).hexdigest()}


def test_rerun_refuses_an_input_file_replaced_by_a_fifo(tmp_path):
    """A run recorded with a motion CSV whose file is now a FIFO: ``--rerun`` (and
    ``--rerun-changed``) refuse it in one line instead of blocking on the hash."""
    import json

    from sfc_pin.runs.spec import RobotSpec, RunSpec

    motion = tmp_path / "motion.csv"
    motion.write_text("t,shoulder,elbow\n0,0,0\n0.2,0.01,0.01\n")
    record = tmp_path / "run.json"
    run = RunSpec(robot=RobotSpec("cicese_arm2"), trajectory=str(motion), duration=0.05)
    record.write_text(json.dumps({"run": run.to_dict(),
                                  "inputs": {"trajectory": file_entry(motion)}}))
    motion.unlink()
    os.mkfifo(motion)
    for extra in ((), ("--rerun-changed",)):
        _one_error(sfc_pin_cli("track", "--rerun", str(record), *extra), "a FIFO")
