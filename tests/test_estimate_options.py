"""``track --no-estimate-friction`` and ``--estimate-com`` reach the adaptive law, and its
record: the friction estimate is absent without friction estimation, the centre of mass
present with it; a law that estimates nothing refuses ``--estimate-com`` and warns about
``--no-estimate-friction``."""

from __future__ import annotations

import json

from .conftest import sfc_pin_cli

BASE = ("track", "cicese_arm2", "--duration", "0.3", "--payload", "0.3", "--quiet")


def _adaptive(tmp_path, *extra):
    out = tmp_path / "run.json"
    proc = sfc_pin_cli(*BASE, "--controller", "sfc-adaptive", *extra, "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    return data["adaptive"], data["run"]


def test_the_estimates_follow_the_options(tmp_path):
    """By default per-joint friction is estimated and no centre of mass; with
    --no-estimate-friction no friction estimate is recorded; with --estimate-com a centre of
    mass [m] (three numbers) is; the run record keeps both options for a rerun."""
    default, run = _adaptive(tmp_path)
    assert default.get("friction") and "final_com_m" not in default
    assert run["estimate_friction"] is True and run["estimate_com"] is False
    mass_only, run = _adaptive(tmp_path, "--no-estimate-friction")
    assert not mass_only.get("friction") and run["estimate_friction"] is False
    with_com, run = _adaptive(tmp_path, "--estimate-com")
    assert len(with_com["final_com_m"]) == 3 and run["estimate_com"] is True


def test_a_law_without_estimates_refuses_or_warns(tmp_path):
    """ctc with --estimate-com: one error line naming the option, exit 2; with
    --no-estimate-friction: one warning line, exit 0."""
    proc = sfc_pin_cli(*BASE, "--controller", "ctc", "--estimate-com")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert proc.stderr.startswith("error: ") and "estimate_com" in proc.stderr
    proc = sfc_pin_cli(*BASE, "--controller", "ctc", "--no-estimate-friction")
    assert proc.returncode == 0, proc.stderr
    warnings = [line for line in proc.stderr.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and "--no-estimate-friction is a no-op" in warnings[0]
