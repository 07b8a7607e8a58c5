"""Recovery from events (simulation/recovery.event_recovery) against errors of known shape,
and scripts/payload_events.py run as it is."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from sfc_pin.errors import SettingsError
from sfc_pin.simulation.recovery import event_recovery

from .conftest import ROOT, sfc_pin_cli

DT = 1e-3


def test_exponential_decay_recovers_at_tau_ln_ratio():
    """Errors jumping to A at each event and decaying as A exp(-(t - T)/tau) are back under
    the bound at the first sample after T + tau ln(A / bound), and peak at A; a span whose
    error never decays ends 'never' (None); one that stays under it recovers at once."""
    t = np.arange(0, 6.0, DT)
    tau, bound = 0.2, 0.01
    amplitude = {1.0: 0.5, 3.0: 0.005, 4.0: 0.3}
    error = np.zeros((t.size, 2))
    for when, a in amplitude.items():
        span = t >= when
        error[span, 1] = a * np.exp(-(t[span] - when) / tau)
    error[t >= 4.0, 0] = 0.02  # a joint left off by more than the bound after 4 s
    first, second, third = event_recovery(t, error, sorted(amplitude), bound)
    expected = tau * math.log(0.5 / bound)
    assert first.peak_error == pytest.approx(0.5, rel=1e-12)
    assert expected <= first.recovery < expected + 1.5 * DT
    assert second.recovery == 0.0 and second.peak_error == pytest.approx(0.005)
    assert third.recovery is None and third.peak_error == pytest.approx(0.3)


def test_bad_inputs_are_refused():
    """Mismatched shapes, times that do not increase and a bound <= 0 are refused."""
    t = np.arange(10) * DT
    with pytest.raises(SettingsError, match="shape"):
        event_recovery(t, np.zeros((9, 2)), [0.0], 0.1)
    with pytest.raises(SettingsError, match="increase"):
        event_recovery(t, np.zeros((10, 2)), [0.005, 0.002], 0.1)
    with pytest.raises(SettingsError, match="bound > 0"):
        event_recovery(t, np.zeros((10, 2)), [0.0], 0.0)


@pytest.mark.slow
def test_payload_events_script_runs_as_it_is(tmp_path):
    """scripts/payload_events.py --quick prints its table (a row per adaptive law, 9 cells
    each); --npz reads a `track --npz` run (made in this process) and gives the same
    recovery as a run of the same schedule in the table would."""
    script = str(ROOT / "scripts" / "payload_events.py")
    proc = subprocess.run([sys.executable, script, "--quick"], capture_output=True,
                          text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    rows = [line for line in proc.stdout.splitlines() if line.startswith("| ur5")]
    assert len(rows) == 2 and all(line.count("|") == 10 for line in rows)
    npz = tmp_path / "run.npz"
    track = sfc_pin_cli("track", "ur5", "--payload-frame", "tool0", "--payload-schedule",
                        "0:0,0.5:5,1.3333333333333333:0", "--duration", "2",
                        "--controller", "sfc-adaptive", "--npz", str(npz), "--quiet")
    assert track.returncode == 0, track.stderr
    proc = subprocess.run([sys.executable, script, "--npz", str(npz), "--events",
                           "0.5,1.3333333333333333"], capture_output=True, text=True,
                          timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    mine = proc.stdout.splitlines()[-1].split("|")[4:-1]
    assert mine == rows[0].split("|")[4:-1]
