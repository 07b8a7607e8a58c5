"""The README's quick start: two commands, the second being exactly what CI runs, and the
first's sfc-pin part runs (shortened)."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys

import pytest

from .conftest import ROOT


def quick_start() -> list[str]:
    """The commands of the README's Quick start section."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return [b.strip() for b in re.findall(r"```bash\n(.*?)```", section, re.S)]


def test_quick_start_has_exactly_two_commands():
    """Two one-line commands: the experiment, then the tests."""
    cmds = quick_start()
    assert len(cmds) == 2 and all("\n" not in c for c in cmds)
    assert "sfc-pin reproduce" in cmds[0] and "pytest" in cmds[1]


def test_ci_runs_the_readme_test_command():
    """.ci/run runs the README's test command, each of its steps word for word and in order,
    with ruff and mypy between the install and the tests."""
    ci = " ".join((ROOT / ".ci" / "run").read_text().replace("\\\n", " ").split())
    steps = [" ".join(step.split()) for step in quick_start()[1].split("&&")]
    places = [ci.find(step) for step in steps]
    assert all(p >= 0 for p in places) and places == sorted(places), (steps, places)
    lint = [ci.find(".venv/bin/ruff check"), ci.find(".venv/bin/mypy")]
    assert places[-2] < min(lint) and max(lint) < places[-1]


@pytest.mark.slow
def test_first_command_runs(tmp_path):
    """The first command's sfc-pin part runs from the repository (a 1 s run)."""
    last = quick_start()[0].split("&&")[-1].strip()
    argv = shlex.split(last)
    assert argv[0].endswith("sfc-pin") and argv[1] == "reproduce"
    proc = subprocess.run([sys.executable, "-m", "sfc_pin", *argv[1:], "--duration", "1",
                           "--out", str(tmp_path / "paper"), "--quiet"], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "paper" / "fig7_sfc_errors.png").is_file()
    assert "sfc" in json.loads((tmp_path / "paper" / "summary.json").read_text())


@pytest.mark.slow  # a new interpreter running a 10 s run of the UR5
def test_python_example_runs_and_prints_what_it_says():
    """The README's Python example runs as printed: the UR5 under sfc-adaptive with a 5 kg
    payload it does not know is ok, its largest RMS error is printed in radians (below
    0.01), and the final estimate is the payload's mass within 2 %."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## One example per command", 1)[1].split("\n## ", 1)[0]
    code = re.findall(r"```python\n(.*?)```", section, re.S)[0]
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    first, second = proc.stdout.splitlines()[:2]
    verdict, rms = first.split()
    assert verdict == "Verdict.OK" and 0 <= float(rms) < 0.01
    assert abs(float(second) - 5.0) < 0.1
