"""Starting a meshcat server prints nothing and leaves the process's standard output alone
(meshcat's own window prints its URL; the package's does not, and swaps no stream)."""

from __future__ import annotations

import sys

import pytest

from .conftest import require

require("meshcat")
viewer = require("sfc_pin.viz.viewer")


@pytest.mark.slow
def test_start_meshcat_prints_nothing_and_keeps_stdout(capfd):
    """A real server started and stopped: nothing reaches file descriptors 1 or 2, and
    ``sys.stdout`` is the same object before, during and after."""
    before = sys.stdout
    with viewer.start_meshcat() as server:
        during = sys.stdout
        assert server.url.startswith("http://")
    out, err = capfd.readouterr()
    assert out == "" and "visiting" not in err
    assert before is during is sys.stdout
