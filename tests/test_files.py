"""Reading the files a user names (``sfc_pin.files.read_input``): a regular file only, never
more than its kind's size, with one line naming the path; and every path option of the
command line refuses a FIFO, a directory and a device that way, without blocking."""

from __future__ import annotations

import os
import re

import pytest

from sfc_pin.errors import RobotFileNotFoundError, SettingsError
from sfc_pin.files import file_kind, read_input

from .conftest import sfc_pin_cli


@pytest.fixture
def specials(tmp_path):
    """A FIFO, a directory, a symlink to the FIFO and a regular file, made in tmp_path."""
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.csv"
    folder.mkdir()
    link = tmp_path / "link.csv"
    link.symlink_to(fifo)
    plain = tmp_path / "plain.csv"
    plain.write_bytes(b"t,a\n0,1\n")
    return {"fifo": fifo, "folder": folder, "link": link, "plain": plain}


def test_a_regular_file_is_read_whole(specials):
    """A regular file within the limit comes back byte for byte; at exactly the limit too."""
    data = specials["plain"].read_bytes()
    assert read_input(specials["plain"], what="x", limit=100, error=SettingsError) == data
    assert read_input(specials["plain"], what="x", limit=len(data), error=SettingsError) \
        == data


@pytest.mark.parametrize(("name", "kind"), [("fifo", "a FIFO"), ("folder", "a directory"),
                                            ("link", "a FIFO")])
def test_what_is_not_a_regular_file_is_refused_without_blocking(specials, name, kind):
    """A FIFO (no writer: a plain open would block for ever), a directory and a symlink to a
    FIFO each raise the given package error naming the path and what it is."""
    path = specials[name]
    with pytest.raises(SettingsError, match=rf"^{re.escape(str(path))} is {kind}, not a regular "
                                          r"file; expected a bank file$"):
        read_input(path, what="bank file", limit=1 << 20, error=SettingsError)


def test_a_device_is_refused_and_not_read():
    """``/dev/zero`` (endless) is refused as a character device before any byte is read."""
    assert file_kind(os.stat("/dev/zero").st_mode) == "a character device"
    with pytest.raises(SettingsError, match=r"/dev/zero is a character device"):
        read_input("/dev/zero", what="trajectory file", limit=10, error=SettingsError)


def test_a_file_beyond_its_limit_is_refused(tmp_path):
    """A sparse file of 1 GiB against a 1 MiB limit: refused by its size, one line."""
    big = tmp_path / "big.csv"
    with big.open("wb") as handle:
        handle.truncate(1 << 30)
    with pytest.raises(SettingsError, match=r"is larger than 1,048,576 bytes"):
        read_input(big, what="trajectory file", limit=1 << 20, error=SettingsError)


def test_a_missing_file_is_not_found(tmp_path):
    """A path that does not exist is the package's FileNotFoundError, naming what it is."""
    with pytest.raises(RobotFileNotFoundError, match=r"^motion file not found: .*absent$"):
        read_input(tmp_path / "absent", what="motion file", limit=10, error=SettingsError)


@pytest.mark.parametrize("option", [["--trajectory"], ["--waypoints"],
                                    ["--cartesian", "--frame", "tool"], ["--sfc"], ["urdf"]])
@pytest.mark.parametrize("name", ["fifo", "folder"])
def test_every_path_option_refuses_a_fifo_and_a_directory(specials, option, name):
    """``track``'s motion files, its bank and its URDF given a FIFO or a directory: one
    ``error:`` line saying what the path is, exit status 2, at once (no read blocks)."""
    path = str(specials[name])
    if option == ["urdf"]:
        args = ["track", path]
    else:
        args = ["track", "cicese_arm2", option[0], path, *option[1:]]
    proc = sfc_pin_cli(*args, "--duration", "0.1")
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert ("is a FIFO" if name == "fifo" else "is a directory") in lines[0]


def test_a_file_that_is_not_a_motion_is_never_echoed(tmp_path):
    """A password-file-like text given as a motion: the errors describe its fields, they do
    not print them (a rerun JSON could point any path at any reader)."""
    secret = "root:$6$saltsalt$hashhashhash:19000:0:99999:7:::"
    for text in (secret + "\n", f"t,shoulder,elbow\n0,0,0\n1,{secret},0\n",
                 f"t,{secret},elbow\n0,0,0\n1,0,0\n"):
        path = tmp_path / "motion.csv"
        path.write_text(text)
        proc = sfc_pin_cli("track", "cicese_arm2", "--trajectory", str(path))
        assert proc.returncode == 2 and proc.stderr.startswith("error: "), proc.stderr
        assert "saltsalt" not in proc.stderr and "99999" not in proc.stderr, proc.stderr
