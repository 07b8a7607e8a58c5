"""Hostile input from the command line, one probe per class: every one answers with a single
``error: ...`` line and exit status 2, no traceback, and writes no file."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from .conftest import ARM_URDF, sfc_pin_cli

ARM = ARM_URDF.read_text()
HEADER = "t,shoulder,elbow\n"


def _files(folder: Path) -> dict[str, Path]:
    """The hostile input files, written into ``folder``."""
    folder.mkdir()
    texts: dict[str, str | bytes] = {
        "nested.urdf": ('<robot name="x"><link name="a">' + "<visual>" * 1000
                        + "</visual>" * 1000 + "</link></robot>"),
        "mass_nan.urdf": ARM.replace('value="23.902"', 'value="nan"'),
        "lower_upper.urdf": ARM.replace('lower="-3.1416" upper="3.1416"',
                                        'lower="2" upper="1"'),
        "inertia.urdf": ARM.replace('ixx="1.266"', 'ixx="-1.266"'),
        "no_velocity.urdf": ARM.replace('velocity="6.2832"', "", 1),
        "effort_neg.urdf": ARM.replace('effort="150"', 'effort="-3"'),
        "planar_mid.urdf": ARM.replace('<joint name="elbow" type="revolute">',
                                       '<joint name="elbow" type="planar">'),
        "latin1.csv": (HEADER + "0,0,0\n1,0.1\xe9,0.1\n").encode("latin-1"),
        "close.csv": HEADER + "0,0,0\n1e-300,0.1,0.1\n1,0.2,0.2\n",
        "huge.toml": ("[joints.shoulder]\nerror = [0.1, 3.0]\nerror_rate = [0.7, 3.0]\n"
                      "output = [48.0, 1e300]\n"),
        "max.toml": ("[joints.shoulder]\nerror = [0.1, 3.0]\nerror_rate = [0.7, 3.0]\n"
                     "output = [48.0, 1e308]\n"),
        "many.toml": "".join(f"[joints.j{i}]\nerror = [1, 2]\nerror_rate = [1, 2]\n"
                             f"output = [1, 2]\n" for i in range(5000)),
    }
    paths = {}
    for name, text in texts.items():
        path = folder / name
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text)
        paths[name] = path
    return paths


PROBES = [
    (["track", "{nested.urdf}"], r"nested more than 32 deep"),
    (["track", "{mass_nan.urdf}"], r"link 'link1' <mass> value='nan'"),
    (["track", "{lower_upper.urdf}"], r"joint 'shoulder' has its lower limit 2 above"),
    (["track", "{inertia.urdf}"], r"link 'link1' has a negative principal moment"),
    (["track", "{no_velocity.urdf}"], r"joint 'shoulder' <limit> has no velocity"),
    (["track", "{effort_neg.urdf}"], r"effort_neg.urdf: Pinocchio cannot build the model: "
                                     r".*min_effort are greater than max_effort"),
    (["track", "{planar_mid.urdf}", "--fixed-base"], r"planar joint inside the chain"),
    (["track", "cicese_arm2", "--trajectory", "{latin1.csv}"], r"line 3: byte 0xe9 is not"),
    (["track", "cicese_arm2", "--trajectory", "{close.csv}"], r"at least 1e-06 s apart"),
    (["check", "{huge.toml}"], r"'output': 1e\+300 is not a finite number of magnitude"),
    (["check", "{max.toml}"], r"'output': 1e\+308 is not a finite number of magnitude"),
    (["check", "{many.toml}"], r"larger than|5,000 joints"),
    (["track", "cicese_arm2", "--sfc", "{many.toml}"], r"larger than|5,000 joints"),
    (["track", "cicese_arm2", "--duration", "1e9"], r"would need about .* TiB"),
    (["track", "cicese_arm2", "--duration", "1e5"], r"would need about .* GiB"),
    (["track", "cicese_arm2", "--duration", "10", "--dt", "1e-12"],
     r"would need about .* PiB"),
]


@pytest.mark.parametrize("args,pattern", PROBES)
def test_hostile_input_is_one_line_exit_2(tmp_path, args, pattern):
    """The probe is refused with one ``error:`` line matching ``pattern``, exit 2, no
    traceback, and the output files asked for are not written."""
    files = _files(tmp_path / "in")
    argv = [str(files[a[1:-1]]) if a.startswith("{") else a for a in args]
    if argv[0] == "track" and "--duration" not in argv:
        argv += ["--duration", "0.5"]
    out = tmp_path / "out"
    out.mkdir()
    argv += ["--json", str(out / "r.json")]
    proc = sfc_pin_cli(*argv, cwd=tmp_path)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    assert re.search(pattern, lines[0]), lines[0]
    assert list(out.iterdir()) == []


def test_byte_order_mark_csv_is_accepted(tmp_path):
    """A CSV saved by a spreadsheet (UTF-8 with a byte-order mark) runs."""
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + (HEADER + "0,1.57,1.57\n1,1.6,1.5\n").encode())
    proc = sfc_pin_cli("track", "cicese_arm2", "--trajectory", str(path), "--duration", "0.5",
                       "--quiet")
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize(("argv", "match"), [
    (["track", "cicese_arm2", "--mass-scale", "1e300"],
     r"mass scale: expected a finite number between 1e-06 and 1e\+06, got 1e\+300"),
    (["track", "ur5", "--payload", "1e30"],
     r"payload mass \[kg\]: expected a finite number between 0 and 100000"),
    (["crosscheck", "cicese_arm2", "--samples", "100000000000000000000"],
     r"samples: expected an integer >= 1 and <= 1,000,000"),
])
def test_values_beyond_double_precision_are_refused_in_one_line(argv, match):
    """A mass scale of 1e300, a payload of 1e30 kg or 1e20 cross-check samples: one
    `error:` line naming the value and its range, exit 2, no traceback."""
    proc = sfc_pin_cli(*argv, "--duration", "0.1") if argv[0] == "track" else \
        sfc_pin_cli(*argv)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(match, lines[0]), proc.stderr


def _one_error(proc, pattern: str) -> None:
    """Exit status 2 and one `error:` line matching ``pattern``, no traceback."""
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert lines[0].startswith("error:") and re.search(pattern, lines[0]), lines[0]


@pytest.mark.parametrize("outputs,pattern", [
    (["--json", "{x.out}", "--npz", "{x.out}"], r"--npz: .*x.out is also the --json file"),
    (["--json", "{x.out}", "--plot", "{sub}/../x.out"], r"--plot: .*expected a file name "
                                                        r"ending in .png"),
    (["--json", "{x.out}", "--npz", "{sub}/../x.out"], r"--npz: .*sub/../x.out is also the "
                                                       r"--json file"),
    (["--plot", "{p.xyz}"], r"--plot: .*p.xyz: expected a file name ending in .png")])
def test_outputs_on_one_file_or_a_plot_not_png_are_refused(tmp_path, outputs, pattern):
    """Two output options naming one file (also by another spelling of its path), or a plot
    that matplotlib would write as PNG under another name, are one error; nothing is
    written."""
    (tmp_path / "sub").mkdir()
    args = [a.replace("{sub}", str(tmp_path / "sub")).replace("{", str(tmp_path) + "/")
            .replace("}", "") for a in outputs]
    _one_error(sfc_pin_cli("track", "cicese_arm2", "--duration", "0.1", "--quiet", *args),
               pattern)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sub"]


def test_sizes_that_multiply_work_are_refused_upfront(tmp_path):
    """Substeps above the stated bound (from the options or a rerun JSON), a delay beyond
    any run's samples and a waypoint file above its row limit are one error each; a rerun
    JSON nested 1e5 deep is one error, not a RecursionError."""
    import json

    from sfc_pin.model.waypoints import MAX_WAYPOINTS
    from sfc_pin.simulation.budget import MAX_SUBSTEPS

    track = ("track", "cicese_arm2", "--duration", "0.1", "--quiet")
    _one_error(sfc_pin_cli(*track, "--substeps", str(MAX_SUBSTEPS + 1)),
               r"substeps: at most 10,000, got 10,001")
    _one_error(sfc_pin_cli(*track, "--delay", "99999999999999999999999"),
               r"delay: at most 20,000,000 samples")
    rerun = tmp_path / "run.json"
    rerun.write_text(json.dumps({"run": {"robot": {"source": "cicese_arm2"},
                                         "substeps": 1_000_000_000, "duration": 0.1}}))
    _one_error(sfc_pin_cli("track", "--rerun", str(rerun)),
               r"substeps: at most 10,000, got 1,000,000,000")
    rerun.write_text("[" * 100_000)
    _one_error(sfc_pin_cli("track", "--rerun", str(rerun)), r"nested too deeply")
    waypoints = tmp_path / "wp.csv"
    waypoints.write_text("shoulder,elbow\n" + "0,0\n0.1,0\n" * (MAX_WAYPOINTS // 2 + 1))
    _one_error(sfc_pin_cli(*track, "--waypoints", str(waypoints)),
               rf"{MAX_WAYPOINTS + 2:,} waypoints; at most {MAX_WAYPOINTS:,}")
