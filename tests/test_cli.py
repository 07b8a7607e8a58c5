"""The command line: every subcommand, its help, its outputs, and every kind of bad input."""

from __future__ import annotations

import json
import os
import re
import signal
import stat
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest

from sfc_pin.app.commands.reproduce import PAPER_FIGURES
from sfc_pin.campaign.store import read_rows
from sfc_pin.runs.paper import run_paper_experiment

from .conftest import ARM_URDF, run_scripts, sfc_pin_cli

#: ``sfc-pin ARGS`` in this process (most tests), or in a new one (``run_process``).
run = sfc_pin_cli


def run_process(*args: str, cwd: Path | None = None, timeout: float = 600,
                stdin: str | None = None, env: dict[str, str] | None = None
                ) -> subprocess.CompletedProcess[str]:
    """``python -m sfc_pin ARGS`` in a subprocess."""
    return subprocess.run([sys.executable, "-m", "sfc_pin", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=timeout, input=stdin, env=env)


def assert_bad_input(proc: subprocess.CompletedProcess[str], pattern: str) -> None:
    """Exit status 2, one line on stderr starting with 'error:', no traceback."""
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), proc.stderr
    assert "Traceback" not in proc.stderr
    assert re.search(pattern, lines[0]), lines[0]


@pytest.mark.parametrize("command", ["check", "reproduce", "track", "bench", "robots"])
def test_help_of_every_subcommand(command):
    """--help works for each subcommand, and those that take options show examples."""
    proc = run(command, "--help")
    assert proc.returncode == 0
    assert f"usage: sfc-pin {command}" in proc.stdout
    if command != "robots":
        assert "examples:" in proc.stdout


def test_check_paper_bank_report_and_json(tmp_path):
    """`check` prints the report; its JSON has the documented layout and finds that P3a
    fails while the stability conditions hold (as derived by hand in test_sectorial)."""
    out = tmp_path / "check.json"
    proc = run("check", "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "shoulder" in proc.stdout and "elbow" in proc.stdout
    data = json.loads(out.read_text())
    assert [j["name"] for j in data["joints"]] == ["shoulder", "elbow"]
    for joint in data["joints"]:
        props = joint["properties"]
        assert set(props) >= {"P1", "P2", "P3a", "P3b", "P4"}
        assert props["P1"]["holds"] and props["P2"]["holds"] and props["P4"]["holds"]
        assert not props["P3a"]["holds"] and props["P3a"]["violations"]
        assert joint["stability_conditions_hold"] is True


def test_check_a_toml_bank(tmp_path):
    """`check FILE.toml` checks the file's bank, joints named as in the file."""
    cfg = tmp_path / "bank.toml"
    cfg.write_text("[joints.a]\nerror = [0.1, 1.0]\nerror_rate = [0.5, 2.0]\n"
                   "output = [5.0, 10.0]\n")
    proc = run("check", str(cfg), "--json", str(tmp_path / "r.json"))
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "r.json").read_text())["joints"][0]["name"] == "a"


@pytest.mark.slow
def test_robots_lists_the_arm_and_example_robots():
    """`robots` is a table of every name with its joints after the default locks, its base,
    tip frame and source (the Panda: 7 joints with its fingers locked, panda_hand_tcp; the
    floating anymal; cassie, which has no URDF, with its reason); --names lists the names,
    the same ones as the table."""
    lines = run("robots").stdout.splitlines()
    assert lines[0].split() == ["robot", "joints", "base", "tip", "frame", "source", "note"]
    rows = {line.split()[0]: line.split() for line in lines[1:]}
    assert rows["panda"][1:5] == ["7", "fixed", "panda_hand_tcp", "example-robot-data"]
    assert rows["cicese_arm2"][1:5] == ["2", "fixed", "tool", "sfc_pin"]
    assert rows["anymal"][2] == "floating" and "no URDF" in " ".join(rows["cassie"])
    names = run("robots", "--names").stdout.split()
    assert names == list(rows) and {"cicese_arm2", "panda", "ur5"} <= set(names)


@pytest.mark.slow
def test_reproduce_short_run(tmp_path):
    """A 2.2 s `reproduce` (its 2 s transient and a fifth of a second) writes the JSON summary
    with every law and the CTC gains, the same numbers as the library's experiment run in
    this process (the command runs the documented experiment with its options), in both
    JSON files."""
    out = tmp_path / "paper"
    summary = tmp_path / "s.json"
    proc = run("reproduce", "--duration", "2.2", "--out", str(out), "--json", str(summary),
               "--no-plots")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(summary.read_text())
    laws = ("sfc", "ctc", "ctc-bounded", "ctc-matched")
    assert set(data) >= {*laws, "transient_s"} and data["transient_s"] == 2.0
    for key in ("rms_error_deg", "max_error_deg", "peak_torque", "torque_limit",
                "saturated_fraction"):
        assert all(len(data[law][key]) == 2 for law in laws)
    assert all(len(data[law]["kp"]) == 2 and len(data[law]["kv"]) == 2 for law in laws[1:])
    library = run_paper_experiment(2.2).to_dict()
    for d in (data, json.loads((out / "summary.json").read_text())):
        assert d.pop("wall_time_s") > 0
        assert d == {k: v for k, v in library.items() if k != "wall_time_s"}
    elbow = f"{data['sfc']['rms_error_deg'][1]:.4f} deg"
    assert any(line.startswith("SFC (paper)") and "elbow" in line and elbow in line
               for line in proc.stdout.splitlines()), proc.stdout


@pytest.mark.slow
def test_track_writes_json_npz_plot(tmp_path):
    """`track` on the Panda writes the documented JSON, an NPZ and a PNG plot."""
    files = {k: tmp_path / f"run.{k}" for k in ("json", "npz", "png")}
    proc = run("track", "panda", "--duration", "1.5", "--json", str(files["json"]),
               "--npz", str(files["npz"]), "--plot", str(files["png"]), "--quiet")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(files["json"].read_text())
    for key in ("robot", "joints", "controller", "rms_error", "relative_rms_error",
                "max_error", "peak_torque", "torque_limit", "saturated_fraction"):
        assert key in data
    assert data["robot"] == "panda" and len(data["joints"]) == 7  # fingers locked
    assert files["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert files["npz"].stat().st_size > 0


def test_track_substeps_reach_the_plant(tmp_path):
    """`--substeps 3` is the run's (recorded in its JSON), and the run is the one RunSpec
    with three RK4 steps per sample gives, not the default one's."""
    from dataclasses import replace

    from sfc_pin.runs.execute import execute
    from sfc_pin.runs.spec import RunSpec

    out = tmp_path / "s.json"
    proc = run("track", "cicese_arm2", "--substeps", "3", "--duration", "0.5", "--quiet",
               "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    spec = RunSpec.from_dict(data["run"])
    assert spec.substeps == 3
    ours = execute(spec).result.metrics().rms_error
    np.testing.assert_allclose(data["rms_error"], ours, rtol=1e-12)
    one = execute(replace(spec, substeps=1)).result.metrics().rms_error
    assert np.abs(one - ours).max() > 1e-9


def test_track_records_imperfections_and_runs_the_baselines(tmp_path):
    """`track` with every imperfection records them in its JSON (the payload frame resolved
    to the tip); the bank baselines run by name."""
    out = tmp_path / "i.json"
    proc = run("track", "cicese_arm2", "--trajectory", "paper", "--sfc", "paper",
               "--duration", "0.5", "--payload", "0.3", "--mass-scale", "1.1",
               "--friction-scale", "0.5", "--encoder", "4096", "--velocity-cutoff", "80",
               "--delay", "2", "--extra-friction", "1,0.5", "--controller", "ctc-bounded",
               "--json", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    assert data["imperfections"] == {"payload_kg": 0.3, "payload_frame": "tool",
                                     "payload_com_m": [0.0, 0.0, 0.0],
                                     "payload_radius_m": 0.0, "payload_inertia_kg_m2": None,
                                     "payload_schedule": None,
                                     "mass_scale": 1.1, "friction_scale": 0.5,
                                     "extra_coulomb_nm": 1.0, "extra_viscous_nms": 0.5,
                                     "extra_friction_joints": None,
                                     "encoder_cpr": 4096,
                                     "velocity_estimator": "difference",
                                     "velocity_cutoff_hz": 80.0,
                                     "delay_samples": 2, "jitter_s": 0.0, "drop_rate": 0.0,
                                     "seed": 0}
    assert data["controller"] == "computed torque, bounded"


@pytest.mark.slow  # a figure
def test_check_plot_writes_the_bank_figure(tmp_path):
    """`check --plot` writes a PNG of the bank."""
    out = tmp_path / "bank.png"
    proc = run("check", "--plot", str(out))
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_track_joint_without_limit_has_null(tmp_path):
    """A joint without an effort limit has null in the JSON's torque_limit."""
    out = tmp_path / "p.json"
    proc = run("track", "double_pendulum", "--duration", "1", "--json", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(out.read_text())["torque_limit"] == [None, None]


def test_track_ctc_and_paper_options(tmp_path):
    """--controller ctc with gains, and --trajectory paper --sfc paper, both run."""
    out = tmp_path / "c.json"
    proc = run("track", str(ARM_URDF), "--controller", "ctc", "--kp", "100", "--kv", "20",
               "--duration", "1", "--json", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(out.read_text())["controller"] == "computed torque"
    proc = run("track", "cicese_arm2", "--trajectory", "paper", "--sfc", "paper",
               "--duration", "1", "--quiet")
    assert proc.returncode == 0, proc.stderr


def test_track_reports_saturated_joints():
    """Gains far too high for the limits: the output names the joints that saturated."""
    proc = run("track", "cicese_arm2", "--controller", "ctc", "--kp", "1e5", "--kv", "600",
               "--trajectory", "paper", "--duration", "0.5", "--no-friction")
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"torque limits reached by: computed torque shoulder \([\d.]+ % of "
                     r"samples\), computed torque elbow",
                     proc.stdout)


@pytest.mark.slow
def test_meshcat_no_wait_leaves_no_server():
    """--meshcat --no-wait prints the viewer URL, plays, and stops its server."""
    env, mark = _marked_environment()
    proc = run_process("track", "cicese_arm2", "--duration", "0.5", "--meshcat", "--no-wait",
                       "--speed", "5", timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"meshcat: http://127\.0\.0\.1:\d+/static/", proc.stdout)
    assert _meshcat_pids(mark) == set()


@pytest.mark.slow
def test_meshcat_waits_for_enter():
    """Without --no-wait the viewer keeps serving until Enter (here from stdin)."""
    env, mark = _marked_environment()
    proc = run_process("track", "cicese_arm2", "--duration", "0.3", "--meshcat", "--speed",
                       "5", stdin="\n", timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "press Enter" in proc.stdout
    assert _meshcat_pids(mark) == set()


@pytest.mark.slow
def test_meshcat_ctrl_c_stops_the_server():
    """Ctrl-C while the viewer waits for Enter: exit status 130, and no server left."""
    import signal
    import time

    env, mark = _marked_environment()
    proc = subprocess.Popen([sys.executable, "-m", "sfc_pin", "track", "cicese_arm2",
                             "--duration", "0.3", "--meshcat", "--speed", "5"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 120
        seen = ""
        while "press Enter" not in seen and time.monotonic() < deadline:
            seen += proc.stdout.read(1)
        assert "press Enter" in seen
        assert _meshcat_pids(mark)  # serving
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pipe in (proc.stdin, proc.stdout, proc.stderr):
            pipe.close()
    assert _meshcat_pids(mark) == set()


def _marked_environment() -> tuple[dict[str, str], bytes]:
    """This process's environment with a variable no other process has, and that variable
    as /proc/PID/environ holds it: the processes the command starts inherit it."""
    mark = f"SFC_PIN_TEST_MARK={uuid.uuid4().hex}"
    name, value = mark.split("=")
    return {**os.environ, name: value}, mark.encode()


def _meshcat_pids(mark: bytes) -> set[int]:
    """The meshcat servers running with ``mark`` in their environment: those started by the
    command under test, not another test's or another program's."""
    found = set()
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
                environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"meshcat.servers.zmqserver" in cmd and mark in environ:
                found.add(int(pid))
    return found


def _bad_files(tmp: Path) -> dict[str, Path]:
    tmp.mkdir(parents=True, exist_ok=True)
    files = {
        "malformed.urdf": '<robot name="x"><link name="a"></robot',
        "nolink.urdf": ('<robot name="x"><link name="a"/><joint name="j" type="revolute">'
                        '<parent link="a"/><child link="zz"/><axis xyz="0 0 1"/>'
                        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'),
        "nan.csv": "t,shoulder,elbow\n0,0,0\n1,nan,0\n",
        "time.csv": "t,shoulder,elbow\n0,0,0\n1,0,0\n0.5,0,0\n",
        "columns.csv": "t,shoulder,wrist\n0,0,0\n1,0,0\n",
        "unknown_joint.toml": ("[joints.wrist]\nerror = [0.1, 1.0]\nerror_rate = [0.5, 2.0]\n"
                               "output = [5.0, 10.0]\n"),
        "partition.toml": ("[joints.shoulder]\nerror = [1.0, 0.1]\nerror_rate = [0.5, 2.0]\n"
                           "output = [5.0, 10.0]\n"),
    }
    for name, text in files.items():
        (tmp / name).write_text(text)
    return {name: tmp / name for name in files}


BAD_TRACK = [
    (["/nonexistent/robot.urdf"], "URDF file not found"),
    (["{malformed.urdf}"], "malformed XML"),
    (["{nolink.urdf}"], "names child link 'zz'"),
    (["pandaa"], "unknown robot 'pandaa'.*panda"),
    (["cicese_arm2", "--trajectory", "{nan.csv}"], "non-finite"),
    (["cicese_arm2", "--trajectory", "{time.csv}"], "time must increase strictly"),
    (["cicese_arm2", "--trajectory", "{columns.csv}"], "unknown columns wrist"),
    (["cicese_arm2", "--lock", "wrist"], "joint 'wrist' not found.*shoulder, elbow"),
    (["cicese_arm2", "--sfc", "{unknown_joint.toml}"], "wrist"),
    (["cicese_arm2", "--sfc", "{partition.toml}"], "shoulder.*error"),
    (["cicese_arm2", "--duration", "-1"], "duration: expected a positive"),
    (["go1"], "floating base.*--fixed-base"),
    (["ur5", "--trajectory", "paper"], "eq. \\(9\\), is for 2 joints"),
    (["cicese_arm2", "--payload", "-1"],
     r"payload mass \[kg\]: expected a finite number between 0 and 100000, got -1"),
    (["cicese_arm2", "--payload", "heavy"], "--payload: expected a mass in kg"),
    (["cicese_arm2", "--mass-scale", "nan"],
     "mass scale: expected a finite number between 1e-06 and 1e.06, got nan"),
    (["cicese_arm2", "--friction-scale", "inf"], "friction scale: expected a finite"),
    (["cicese_arm2", "--payload", "1", "--payload-frame", "hand"],
     "payload frame 'hand' not found on robot 'cicese_arm2'; frames are: .*tool"),
    (["cicese_arm2", "--encoder", "1"], "counts per revolution: expected an integer >= 2"),
    (["cicese_arm2", "--encoder", "100", "--velocity-cutoff", "0"], "velocity cut-off"),
    (["cicese_arm2", "--delay", "-1"], "delay: expected a whole number of samples >= 0"),
    (["cicese_arm2", "--substeps", "0"], "substeps: expected an integer >= 1, got 0"),
]


@pytest.mark.parametrize("args,pattern", BAD_TRACK)
def test_track_bad_input(tmp_path, args, pattern):
    """Bad input: exit 2, a one-line error, no traceback, and no output file written."""
    files = _bad_files(tmp_path / "in")
    argv = [str(files[a[1:-1]]) if a.startswith("{") else a for a in args]
    if "--duration" not in argv:
        argv += ["--duration", "1"]
    out = tmp_path / "out"
    out.mkdir()
    proc = run("track", *argv, "--quiet", "--json", str(out / "r.json"),
               "--npz", str(out / "r.npz"), "--html", str(out / "r.html"))
    assert_bad_input(proc, pattern)
    assert not any(out.iterdir())


def test_check_bad_toml(tmp_path):
    """`check` on a file with an invalid partition fails cleanly and writes no JSON."""
    files = _bad_files(tmp_path)
    proc = run("check", str(files["partition.toml"]), "--json", str(tmp_path / "x.json"))
    assert_bad_input(proc, "shoulder")
    assert not (tmp_path / "x.json").exists()


def test_reproduce_bad_duration(tmp_path):
    """`reproduce --duration 0` is refused before any work."""
    proc = run("reproduce", "--duration", "0", "--out", str(tmp_path / "o"))
    assert_bad_input(proc, "duration")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args,pattern", [
    (["--payload", "-2"], "payload mass"),
    (["--payload-frame", "gripper"], "payload frame 'gripper' not found"),
    (["--encoder", "0"], "integer >= 2"),
    (["--encoder", "4096", "--velocity-estimator", "median"],
     "velocity estimator 'median' unknown; estimators are: kalman, observer, difference"),
    (["--velocity-estimator", "kalman"], "estimator: only with an encoder"),
    (["--delay", "-3"], "delay"),
])
def test_reproduce_bad_imperfections(tmp_path, args, pattern):
    """`reproduce` refuses bad imperfections before any work, writing nothing."""
    proc = run("reproduce", *args, "--out", str(tmp_path / "o"))
    assert_bad_input(proc, pattern)
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_reproduce_records_imperfections(tmp_path):
    """`reproduce` with imperfections records them in its JSON, the tip frame resolved (a
    half-second run: the record does not depend on the length)."""
    summary = tmp_path / "s.json"
    proc = run("reproduce", "--duration", "0.5", "--payload", "0.1", "--delay", "1",
               "--out", str(tmp_path / "o"), "--json", str(summary), "--no-plots")
    assert proc.returncode == 0, proc.stderr
    imp = json.loads(summary.read_text())["imperfections"]
    assert imp["payload_kg"] == 0.1 and imp["payload_frame"] == "tool"
    assert imp["delay_samples"] == 1 and imp["encoder_cpr"] is None
    assert "imperfections: payload_kg = 0.1" in proc.stdout


@pytest.mark.slow
def test_scripts_run_as_they_are(tmp_path):
    """The example scripts run with their short-run flags and print what they promise: the
    paper's comparison (SFC elbow error far below computed torque's, as in the paper), one
    line per joint of the tracked robot, the campaign's per-controller and paired lines
    with its rows on disk, and the hold-any-robot table (the UR5 at 5 kg: held by the SFC
    whose design was told the payload and by the one whose default design is sized for the
    heaviest payload its motion can carry); --help shows the module docstring. The scripts
    run one after the other in one interpreter, each as ``python SCRIPT ARGS`` runs it."""
    out = tmp_path / "campaign"
    runs = run_scripts(["reproduce_paper.py", "--duration", "3"],
                       ["track.py", "cicese_arm2", "--duration", "0.6", "--payload", "0.2"],
                       ["campaign.py", "--runs", "2", "--duration", "0.5", "--out", str(out),
                        "--jobs", "1"],
                       ["hold_any_robot.py", "--quick"],
                       ["panda_square.py", "--quick", "--out", str(tmp_path)],
                       *([name, "--help"] for name in SCRIPTS))
    for name, (status, _, err) in zip([*SCRIPTS, *SCRIPTS], runs, strict=True):
        assert status == 0, (name, err)
    stdout = [text for _, text, _ in runs]
    rms = {line.split("  ")[0]: [float(x) for x in
                                  line.split("RMS error [deg]:")[1].split("peak")[0].split(",")]
           for line in stdout[0].splitlines()}
    assert rms["sectorial fuzzy"][1] * 10 < rms["computed torque"][1]
    lines = stdout[1].strip().splitlines()
    assert len(lines) == 2 and all("RMS error" in line for line in lines)
    lines = stdout[2].strip().splitlines()
    assert [line.split()[:3] for line in lines[:2]] == [["sfc", "ok", "2/2,"],
                                                        ["ctc", "ok", "2/2,"]]
    assert lines[2].startswith("paired over 2 plants: sfc better in")
    assert len(read_rows(out / "runs.csv")) == 4 and (out / "summary.json").is_file()
    cells = {line.split(" | ")[2]: line.split(" | ")[-1].strip(" |")
             for line in stdout[3].splitlines()[2:]}
    assert set(cells) == {"sfc (design told)", "sfc (not told)", "sfc-adaptive", "ctc",
                          "ctc-adaptive"}
    assert cells["sfc (design told)"] == "ok" and cells["sfc (not told)"] == "ok"
    errors = {line.split()[0]: float(line.split("RMS ")[1].split(" mm")[0])
              for line in stdout[4].splitlines()[1:]}
    assert set(errors) == {"sfc", "sfc-adaptive", "ctc", "ctc-adaptive"}
    assert errors["sfc-adaptive"] < errors["sfc"] and (tmp_path / "square.csv").is_file()
    for name, (status, text, _) in zip(SCRIPTS, runs[5:], strict=True):
        assert status == 0 and "through the Python API" in text, (name, status, text)


#: The example scripts of scripts/ that test_scripts_run_as_they_are runs.
SCRIPTS = ("reproduce_paper.py", "track.py", "campaign.py", "hold_any_robot.py",
           "panda_square.py")

@pytest.mark.slow  # a new interpreter per choice: the slow tier
@pytest.mark.parametrize("pure", ["0", "1"])
def test_version_names_the_hot_path(pure):
    """--version says which hot path runs: the compiled kernels, or the NumPy references
    when SFC_PIN_PURE=1 (decided once, at import)."""
    proc = subprocess.run([sys.executable, "-m", "sfc_pin", "--version"], capture_output=True,
                          text=True, timeout=120, env=dict(os.environ, SFC_PIN_PURE=pure))
    assert proc.returncode == 0, proc.stderr
    expected = "NumPy reference" if pure == "1" else "compiled kernels"
    assert expected in proc.stdout and proc.stdout.startswith("sfc-pin ")


# --- outputs, signals, pipes ------------------------------------------------------------

def _no_temp_files(folder: Path) -> None:
    leftovers = [p for p in folder.rglob(".*")]
    assert leftovers == [], leftovers


BAD_OUTPUTS = [
    (["track", "cicese_arm2", "--json", "{dir}"], r"--json: .* is a folder"),
    (["track", "cicese_arm2", "--json", "{file}/x.json"], r"--json: .* is not a folder"),
    (["track", "cicese_arm2", "--json", "{missing}/x.json"], r"--json: .* does not exist"),
    (["track", "cicese_arm2", "--json", "/proc/sfc-pin-x.json"],
     r"--json: .* no file can be created in /proc"),
    (["track", "cicese_arm2", "--json", ""], r"--json: empty path"),
    (["track", "cicese_arm2", "--json", "{tmp}/a.json", "--plot", "{dir}"],
     r"--plot: .* is a folder"),
    (["track", "cicese_arm2", "--html", "{dir}"], r"--html: .* is a folder"),
    (["track", "cicese_arm2", "--npz", "{file}/r.npz"], r"--npz: .* is not a folder"),
    (["reproduce", "--out", "{file}", "--no-plots"], r"--out: .* is not a folder"),
    (["reproduce", "--json", ""], r"--json: empty path"),
    (["check", "--json", "{dir}"], r"--json: .* is a folder"),
    (["check", "--json", ""], r"--json: empty path"),
    (["bench", "--quick", "--json", "{dir}"], r"--json: .* is a folder"),
]


@pytest.mark.parametrize("args,pattern", BAD_OUTPUTS)
def test_bad_output_refused_before_the_run(tmp_path, args, pattern):
    """Every bad output path is a one-line error with exit 2, found before the run (no
    table printed, nothing else written, no temporary file left)."""
    (tmp_path / "dir").mkdir()
    (tmp_path / "file").write_text("keep")
    names = {"dir": tmp_path / "dir", "file": tmp_path / "file",
             "missing": tmp_path / "missing", "tmp": tmp_path}
    argv = [a.format(**names) for a in args]
    if args[0] in ("track", "reproduce"):
        argv += ["--duration", "0.5"]
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    proc = run(*argv, cwd=tmp_path)
    assert_bad_input(proc, pattern)
    assert proc.stdout == ""
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before
    assert (tmp_path / "file").read_text() == "keep"


def test_outputs_through_a_device_and_a_symlink(tmp_path):
    """A character device (made here, numbers of /dev/null) stays a device; a symlink is
    followed: the file it names gets the JSON, the link stays a link."""
    dev = tmp_path / "null"
    os.mknod(dev, stat.S_IFCHR | 0o666, os.stat("/dev/null").st_rdev)
    real = tmp_path / "real.json"
    real.write_text("stale")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    proc = run("track", "cicese_arm2", "--duration", "0.5", "--quiet", "--json", str(dev),
               "--npz", str(link))
    assert proc.returncode == 0, proc.stderr
    assert stat.S_ISCHR(os.stat(dev).st_mode)
    assert link.is_symlink() and os.readlink(link) == str(real)
    import numpy as np

    with np.load(real) as data:
        assert list(data["joint_names"]) == ["shoulder", "elbow"]
    _no_temp_files(tmp_path)


def _signal_when(args: list[str], cwd: Path, stream: str, marker: str,
                 sig: int) -> subprocess.CompletedProcess[str]:
    """Run the command, send ``sig`` once ``marker`` appears on ``stream``; its result."""
    proc = subprocess.Popen([sys.executable, "-m", "sfc_pin", *args], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    pipe = proc.stdout if stream == "stdout" else proc.stderr
    seen = ""
    try:
        while marker not in seen:
            chunk = pipe.read(1)
            if not chunk:
                break
            seen += chunk
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = (seen + out, err) if stream == "stdout" else (out, seen + err)
    return subprocess.CompletedProcess(args, proc.returncode, *text)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_signal_during_the_run_writes_nothing(tmp_path, sig):
    """SIGTERM, Ctrl-C or SIGHUP while simulating: exit 128 + N, no file of the set, no
    temporary file."""
    proc = _signal_when(["track", "cicese_arm2", "--duration", "600", "--json", "a.json",
                         "--plot", "a.png", "--npz", "a.npz"], tmp_path, "stderr",
                        "simulating", sig)
    assert proc.returncode == 128 + sig, proc.stderr
    assert "Traceback" not in proc.stderr
    assert sorted(os.listdir(tmp_path)) == []


@pytest.mark.slow
def test_sigterm_while_writing_figures_leaves_all_or_nothing(tmp_path):
    """SIGTERM once the comparison is printed (figures being written): either the whole
    set of 8 figures and 2 summaries is there, or none of it, and no temporary file; exit 0
    only with the whole set. A stop that lands once the files are moving into place exits
    143 with the whole set (the move is finished first), so 143 allows both."""
    proc = _signal_when(["reproduce", "--duration", "1", "--out", "paper", "--json",
                         "s.json"], tmp_path, "stdout", "wall time", signal.SIGTERM)
    assert proc.returncode in (0, 128 + signal.SIGTERM), proc.stderr
    assert "Traceback" not in proc.stderr
    names = sorted(p.name for p in tmp_path.rglob("*") if p.is_file())
    full = sorted([*PAPER_FIGURES, "summary.json", "s.json"])
    assert names in ([], full), names
    assert proc.returncode != 0 or names == full
    _no_temp_files(tmp_path)


@pytest.mark.slow
def test_closed_output_pipe_is_quiet():
    """`sfc-pin robots --names` into a pipe nobody reads: exit 141 (as SIGPIPE), nothing on
    stderr."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # no reader: the first write fails with EPIPE
    try:
        proc = subprocess.run([sys.executable, "-m", "sfc_pin", "robots", "--names"],
                              stdout=write_end,
                              stderr=subprocess.PIPE, text=True, timeout=600)
    finally:
        os.close(write_end)
    assert proc.returncode == 141
    assert proc.stderr == ""


def test_kp_kv_refused_with_the_sfc():
    """--kp / --kv with the sectorial fuzzy controller are refused, not ignored."""
    for option in ("--kp", "--kv"):
        proc = run("track", "cicese_arm2", "--duration", "0.5", option, "10")
        assert_bad_input(proc, r"kp, kv: sfc takes its gains from the fuzzy bank")


def mirrored_bank(folder: Path) -> Path:
    """A TOML bank failing the stability conditions: Table 1 with mirrored columns."""
    from sfc_pin.fuzzy.bank import SectorialFuzzyBank
    from sfc_pin.fuzzy.config import bank_to_toml
    from sfc_pin.fuzzy.rules import JointPartition
    paper = SectorialFuzzyBank.paper()
    mirrored = SectorialFuzzyBank([
        JointPartition(p.error, p.error_rate, p.output,
                       tuple(tuple(row[::-1]) for row in p.rules), p.name)
        for p in paper.partitions])
    bank = folder / "mirrored.toml"
    bank.write_text(bank_to_toml(mirrored))
    return bank


def test_unstable_bank_refused_unless_allowed(tmp_path):
    """A --sfc bank failing the stability conditions (Table 1 with mirrored columns) is
    refused; with --allow-unstable it runs with one warning line (then the run's verdict,
    if it is not ok)."""

    bank = mirrored_bank(tmp_path)
    args = ("track", "cicese_arm2", "--sfc", str(bank), "--duration", "0.5", "--quiet")
    assert_bad_input(run(*args, "--json", str(tmp_path / "x.json")),
                     r"fails the conditions of the stability proof for joint\(s\) "
                     r"shoulder, elbow.*--allow-unstable")
    assert not (tmp_path / "x.json").exists()
    proc = run(*args, "--allow-unstable")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines[0].startswith("warning: the bank in"), proc.stderr
    assert all(line.startswith("warning: joint ") for line in lines[1:]), proc.stderr


def test_huge_runs_refused_with_the_memory_they_need():
    """--duration 1e9, 1e5 and --dt 1e-12: one-line errors saying how much memory the run
    would need, before allocating it."""
    for duration, dt, need in (("1e9", "1e-3", "TiB"), ("1e5", "1e-3", "GiB"),
                               ("10", "1e-12", "PiB")):
        proc = run("track", "cicese_arm2", "--duration", duration, "--dt", dt, "--quiet")
        assert_bad_input(proc, rf"would need about [0-9.]+ {need}")


def test_urdf_warnings_are_one_line(tmp_path):
    """A URDF warning (effort="0") is one `warning:` line on stderr, naming the joint."""
    path = tmp_path / "arm.urdf"
    path.write_text(ARM_URDF.read_text().replace('effort="150"', 'effort="0"'))
    proc = run("track", str(path), "--duration", "0.5", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.strip().splitlines() == [
        "warning: arm.urdf: joint(s) shoulder have no effort limit (effort=\"0\" or no "
        "<limit>): their torques are never clipped"]


def test_track_rerun_gives_the_same_numbers(tmp_path):
    """`track --rerun RUN.json` reruns what a `track --json` file records (robot, payload,
    start error, law) and writes the same JSON; a file without a run, a ROBOT given with it
    and no ROBOT at all are one-line errors."""
    first, again = tmp_path / "a.json", tmp_path / "b.json"
    proc = run("track", "ur5", "--payload", "2", "--initial-error", "0.1", "--controller",
               "ctc", "--kp", "400", "--kv", "40", "--duration", "1", "--quiet", "--json",
               str(first))
    assert proc.returncode == 0, proc.stderr
    proc = run("track", "--rerun", str(first), "--quiet", "--json", str(again))
    assert proc.returncode == 0, proc.stderr
    a, b = json.loads(first.read_text()), json.loads(again.read_text())
    assert a["run"]["kp"] == [400.0] and a == b
    (tmp_path / "empty.json").write_text("{}")
    assert_bad_input(run("track", "--rerun", str(tmp_path / "empty.json")), r"holds no run")
    assert_bad_input(run("track", "ur5", "--rerun", str(first)), r"give no ROBOT with it")
    assert_bad_input(run("track"), r"ROBOT: expected a URDF path or a robot name")


@pytest.mark.parametrize("options,named", [
    (["--payload", "5"], "--payload"), (["--duration", "2"], "--duration"),
    (["--controller", "ctc"], "--controller"), (["--controller", "sfc"], "--controller"),
    (["--no-friction", "--delay", "1"], "--no-friction, --delay")])
def test_track_rerun_refuses_run_options(tmp_path, options, named):
    """A run option beside --rerun (even one equal to its default) is one error naming it
    and nothing is written: the rerun never silently runs another run than asked."""
    first, again = tmp_path / "a.json", tmp_path / "b.json"
    assert run("track", "cicese_arm2", "--duration", "0.1", "--quiet", "--json",
               str(first)).returncode == 0
    proc = run("track", "--rerun", str(first), *options, "--json", str(again))
    assert_bad_input(proc, rf"--rerun: .*give no run option with it \(given: {named}\)")
    assert not again.exists()
    assert_bad_input(run("track", "cicese_arm2", "--rerun-changed"),
                     r"--rerun-changed: give it with --rerun")


def test_track_rerun_checks_its_input_files(tmp_path):
    """`track --json` records each input file's absolute path and SHA-256; a rerun from
    another folder runs the same motion, a changed file is refused (or run with one warning
    under --rerun-changed), a missing one is refused, naming it."""
    import hashlib

    motion = tmp_path / "wp.csv"
    motion.write_text("shoulder,elbow\n0,0\n0.1,0.1\n")
    first, again = tmp_path / "a.json", tmp_path / "b.json"
    assert run("track", "cicese_arm2", "--waypoints", "wp.csv", "--duration", "0.1",
               "--quiet", "--json", "a.json", cwd=tmp_path).returncode == 0
    record = json.loads(first.read_text())
    assert record["run"]["trajectory"] == str(motion)
    assert record["inputs"] == {"trajectory": {
        "path": str(motion), "sha256": hashlib.sha256(motion.read_bytes()).hexdigest()}}
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    proc = run("track", "--rerun", str(first), "--quiet", "--json", str(again), cwd=elsewhere)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(again.read_text())["rms_error"] == record["rms_error"]
    motion.write_text("shoulder,elbow\n0,0\n0.2,0.1\n")
    again.unlink()
    assert_bad_input(run("track", "--rerun", str(first), "--json", str(again)),
                     r"--rerun: the trajectory file .*wp.csv is not the one .*a.json records "
                     r"\(its SHA-256 differs\); --rerun-changed")
    assert not again.exists()
    proc = run("track", "--rerun", str(first), "--rerun-changed", "--quiet")
    assert proc.returncode == 0 and proc.stderr.strip().splitlines() == [
        f"warning: --rerun-changed: the trajectory file {motion} is not the one {first} "
        "records; running it as it is now"]
    motion.unlink()
    assert_bad_input(run("track", "--rerun", str(first), "--rerun-changed"),
                     rf"trajectory file named by .*a.json not found: {motion}")


def test_track_waypoints_and_cartesian_paths(tmp_path):
    """--waypoints runs a jerk-limited motion through joint waypoints from rest; --cartesian
    moves a frame along a square by differential IK and reports the frame's errors in mm in
    the table and the JSON (a small IK residual); mixing motions or a --frame without
    --cartesian are one-line errors."""
    import numpy as np
    import pinocchio as pin

    import sfc_pin
    from sfc_pin.model.trajectory import default_start

    robot = sfc_pin.load_robot("panda", geometry=False)
    start = default_start(robot)
    waypoints = tmp_path / "w.csv"
    waypoints.write_text(",".join(robot.joint_names) + "\n" + "\n".join(
        ",".join(f"{x:.5f}" for x in start + offset) for offset in
        (0.0 * start, 0.2 * np.where(np.arange(7) % 2, 1.0, -1.0), 0.0 * start)) + "\n")
    out = tmp_path / "w.json"
    proc = run("track", "panda", "--waypoints", str(waypoints), "--duration", "6",
               "--quiet", "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    record = json.loads(out.read_text())
    assert record["run"]["trajectory_kind"] == "waypoints" and record["verdict"] == "ok"
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.configuration(start))
    p0 = data.oMf[robot.model.getFrameId("panda_hand_tcp")].translation
    square = tmp_path / "square.csv"
    corners = [p0 + np.array(step) for step in
               ((0, 0, 0), (0.1, 0, 0), (0.1, 0.1, 0), (0, 0.1, 0), (0, 0, 0))]
    square.write_text("t,x,y,z\n" + "\n".join(
        f"{t},{c[0]:.6f},{c[1]:.6f},{c[2]:.6f}" for t, c in zip((0, 1, 2, 3, 4), corners,
                                                             strict=True)) + "\n")
    out = tmp_path / "c.json"
    proc = run("track", "panda", "--cartesian", str(square), "--frame", "panda_hand_tcp",
               "--duration", "5", "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    record = json.loads(out.read_text())
    assert record["frame"] == "panda_hand_tcp" and record["ik_residual_mm"] < 0.1
    assert 0 <= record["frame_position_rms_mm"] <= record["frame_position_max_mm"] < 5
    assert "frame panda_hand_tcp: position error RMS" in proc.stdout
    assert_bad_input(run("track", "panda", "--waypoints", str(waypoints), "--trajectory",
                         "paper"), r"give one motion")
    assert_bad_input(run("track", "panda", "--frame", "panda_hand_tcp"),
                     r"--frame: give it with --cartesian")


def test_quiet_means_the_same_on_every_command(tmp_path):
    """Every command has --quiet worded alike; under it `check` of a bank that fails the
    proof's conditions prints nothing on stdout and one warning naming the joints, and
    `check` of the paper's bank (conditions hold) prints nothing at all (`robots --quiet`:
    the next test)."""
    from sfc_pin.app.arguments import QUIET_HELP
    from sfc_pin.app.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name, parser in sub.choices.items():  # type: ignore[union-attr]
        quiet = [a for a in parser._actions if "--quiet" in a.option_strings]
        assert quiet and quiet[0].help.startswith(QUIET_HELP), name
    bank = mirrored_bank(tmp_path)
    proc = run("check", str(bank), "--quiet")
    assert proc.returncode == 0 and proc.stdout == "", proc
    assert re.fullmatch(r"warning: the bank fails the conditions of the stability proof on "
                        r"shoulder, elbow .*\n", proc.stderr), proc.stderr
    proc = run("check", "--quiet")
    assert (proc.returncode, proc.stdout, proc.stderr) == (0, "", "")


@pytest.mark.slow
def test_quiet_robots_prints_only_the_robots_that_do_not_load():
    """`robots --quiet` prints only the robots that do not load, as warnings (it loads every
    robot: the slow tier)."""
    proc = run("robots", "--quiet")
    assert proc.returncode == 0 and proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert lines and all(re.match(r"warning: \S+: does not load: ", x) for x in lines), lines


def _track(capsys, *args: str) -> tuple[int, str, list[str]]:
    """``sfc-pin track ARGS`` in this process (the one entry point, ``main``): the exit
    status, standard output, and the lines of standard error."""
    from sfc_pin.app.cli import main

    status = main(["track", *args])
    out, err = capsys.readouterr()
    return status, out, err.splitlines()


@pytest.mark.parametrize("option,value,pattern", [
    ("--extra-friction", "-1",
     r"extra friction Coulomb \[N m\]: expected a finite number >= 0, got -1"),
    ("--extra-friction", "1,nan",
     r"extra friction viscous \[N m s/rad\]: expected a finite number >= 0"),
    ("--extra-friction", "1,0.5,2",
     r"extra friction: expected COULOMB\[,VISCOUS\] \(one or two numbers"),
    ("--extra-friction", "1,x",
     r"--extra-friction: expected COULOMB\[,VISCOUS\] in N m and N m s/rad, or a "
     r"FILE.toml, got '1,x'"),
    ("--jitter", "0.001", r"jitter \[s\]: expected below the sample period 0.001 s"),
    ("--jitter", "-0.0001", r"jitter \[s\]: expected a number >= 0"),
    ("--drop-rate", "1", r"drop rate: expected a number >= 0 and below 1, got 1.0"),
    ("--drop-rate", "often", r"--drop-rate: expected a probability, got 'often'"),
    ("--seed", "-3", r"seed: expected an integer >= 0, got -3"),
])
def test_bad_imperfection_values_are_one_error_line(capsys, tmp_path, option, value, pattern):
    """A bad --extra-friction (negative, NaN, a third value, not a number), a jitter of a
    whole sample or negative, a drop rate of 1 or not a number, a negative seed: exit status
    2, one `error:` line saying what was expected, no output file."""
    out = tmp_path / "r.json"
    status, _, err = _track(capsys, str(ARM_URDF), option, value, "--duration", "0.1",
                            "--json", str(out))
    assert status == 2 and len(err) == 1 and err[0].startswith("error: "), err
    assert re.search(pattern, err[0]), err[0]
    assert not out.exists()


def test_friction_scale_without_friction_warns_and_imperfections_rerun(capsys, tmp_path):
    """On a robot whose URDF has no friction, --friction-scale 2 prints one `warning:` line
    saying it changes nothing; --extra-friction, --jitter, --drop-rate and --seed are
    recorded in the JSON (the run's imperfections and their record) and --rerun gives the
    same run."""
    from .test_actuation import DISC  # a free disc, given the travel and motor of a joint

    urdf = tmp_path / "disc.urdf"
    urdf.write_text(DISC.replace('lower="-1e6" upper="1e6" effort="100" velocity="100"',
                                 'lower="-3" upper="3" effort="10" velocity="5"'))
    status, _, err = _track(capsys, str(urdf), "--friction-scale", "2", "--duration", "0.1",
                            "--quiet")
    lines = [line for line in err if "friction" in line]
    assert status == 0 and len(lines) == 1, err
    assert lines[0].startswith("warning: --friction-scale 2 is a no-op: disc's URDF has no "
                               "friction; --extra-friction adds friction the model does not "
                               "know")
    first, again = tmp_path / "a.json", tmp_path / "b.json"
    status, _, err = _track(capsys, str(urdf), "--extra-friction", "0.2,0.05", "--jitter",
                            "0.0004", "--drop-rate", "0.1", "--seed", "5", "--duration", "0.2",
                            "--initial-error", "0.1", "--json", str(first), "--quiet")
    assert status == 0, err
    record = json.loads(first.read_text())
    imperfections = record["run"]["imperfections"]
    assert imperfections["extra_friction"] == [0.2, 0.05]
    assert (imperfections["jitter"], imperfections["drop_rate"], imperfections["seed"]) == \
        (0.0004, 0.1, 5)
    shown = record["imperfections"]
    assert (shown["extra_coulomb_nm"], shown["extra_viscous_nms"], shown["jitter_s"],
            shown["drop_rate"], shown["seed"]) == (0.2, 0.05, 0.0004, 0.1, 5)
    assert _track(capsys, "--rerun", str(first), "--json", str(again), "--quiet")[0] == 0
    rerun = json.loads(again.read_text())
    assert rerun["run"] == record["run"] and rerun["rms_error"] == record["rms_error"]


@pytest.mark.parametrize(("args", "pattern"), [
    (("track", "ur5", "--duration", "abc"), r"^error: sfc-pin track: argument --duration: "
                                            r"invalid float value: 'abc'"),
    (("track", "ur5", "--initial-error", "nan"), r"--initial-error: expected finite numbers"),
    (("track", "ur5", "--controller", "foo"), r"invalid choice: 'foo'"),
    (("track", "ur5", "--bogus"), r"^error: sfc-pin: unrecognized arguments: --bogus"),
    ((), r"required: COMMAND \(see sfc-pin --help\)$"),
])
def test_arguments_the_parser_refuses_are_one_error_line(args, pattern):
    """What argparse itself refuses (a bad type, a bad choice, an unknown option, no
    command) is one 'error:' line naming the command and its --help, exit status 2, without
    argparse's usage block."""
    proc = run(*args)
    assert_bad_input(proc, pattern)
    assert "usage:" not in proc.stderr
