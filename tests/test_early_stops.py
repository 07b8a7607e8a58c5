"""Stops during the command's first imports: the ``sfc-pin`` entry point holds them from its
first line, so a Ctrl-C or SIGTERM that arrives while the command line's modules import ends
the command with its one-line message and 130 / 143, not a traceback from inside an import.
Each case sends the stop from the process to itself at a chosen line, so nothing depends on
timing."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import pytest

#: A program that runs the entry point as the console script does, stopping itself with
#: SIG right after the hold begins and before the command line is imported.
PROGRAM = textwrap.dedent("""
    import os, signal, sys
    from sfc_pin.stops import hold_from_start
    hold_from_start()
    os.kill(os.getpid(), signal.{sig})   # arrives while the imports below have yet to run
    from sfc_pin.app.entry import main
    sys.exit(main(["track", "cicese_arm2", "--duration", "0.2"]))
""")
#: The same without the hold: what a stop in the imports did before.
UNHELD = textwrap.dedent("""
    import os, signal, sys
    os.kill(os.getpid(), signal.{sig})
    from sfc_pin.app.cli import main
    sys.exit(main(["track", "cicese_arm2", "--duration", "0.2"]))
""")


def _run(program: str, sig: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", program.format(sig=sig)],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "status", "message"), [("SIGINT", 130, "interrupted"),
                                                        ("SIGTERM", 143,
                                                         "terminated (SIGTERM)")])
def test_a_stop_during_the_first_imports_ends_the_command_cleanly(sig, status, message):
    """Held from the start: the command's message alone on stderr, its exit status, nothing
    on stdout; without the hold the same stop kills the program inside the import (a
    traceback for Ctrl-C, death by the signal for SIGTERM)."""
    proc = _run(PROGRAM, sig)
    assert proc.returncode == status, proc.stderr
    assert proc.stderr.strip() == message and proc.stdout == ""
    bare = _run(UNHELD, sig)
    assert bare.returncode != status
    assert bare.returncode == -getattr(signal, sig) or "Traceback" in bare.stderr


def test_importing_the_entry_point_holds_nothing_in_a_thread():
    """``hold_from_start`` outside the main thread leaves the signals alone (a host
    program's), and importing ``sfc_pin.app.cli`` never holds anything. Compared with the
    state before (a test run earlier in this process may have imported the entry point,
    which holds from its start), and the module run again if it was imported already."""
    import importlib
    import threading

    from sfc_pin import stops

    before = {s: signal.getsignal(s) for s in stops.STOP_SIGNALS}
    held = (stops._holding, dict(stops._before_start))
    worker = threading.Thread(target=stops.hold_from_start)
    worker.start()
    worker.join()
    if "sfc_pin.app.cli" in sys.modules:
        importlib.reload(sys.modules["sfc_pin.app.cli"])
    else:
        import sfc_pin.app.cli  # noqa: F401

    assert {s: signal.getsignal(s) for s in stops.STOP_SIGNALS} == before
    assert (stops._holding, dict(stops._before_start)) == held


@pytest.mark.slow
def test_a_stop_while_the_hold_is_being_set_is_held():
    """A stop signal delivered right after its handler is set (the others not yet) is noted
    by the hold, not raised from inside it: the console script's first line."""
    code = textwrap.dedent("""
        import os, signal
        from sfc_pin import stops
        real = signal.signal
        sent = []
        def set_then_signal(signum, handler):
            old = real(signum, handler)
            if not sent:
                sent.append(signum)
                os.kill(os.getpid(), signum)
            return old
        signal.signal = set_then_signal
        stops.hold_from_start()
        signal.signal = real
        print(stops._holding, stops._held == sent[0])
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True", "True"]


#: Runs the command line with ARGV as the console script does, then prints every module from
#: outside the package that was first imported after the command's held imports.
LATE = textwrap.dedent("""
    import sys
    import sfc_pin.app.cli as cli
    late, held = [], cli.import_quietly

    def note(event, args):
        if event == "import" and args[0] not in sys.modules:
            late.append(args[0])

    def quietly(modules):
        held(modules)
        sys.addaudithook(note)

    cli.import_quietly = quietly
    status = cli.main(sys.argv[1:])
    print("late:", *sorted({m for m in late if m.split(".")[0] != "sfc_pin"}))
    sys.exit(status)
""")


@pytest.mark.slow
@pytest.mark.parametrize("argv", [
    ["track", "ur5", "--duration", "0.2", "--quiet"],
    ["track", "panda", "--duration", "0.2", "--quiet", "--plot", "track.png"],
    ["reproduce", "--quiet", "--out", "paper"],
    ["robots"],
])
def test_a_command_imports_nothing_outside_the_package_once_its_stops_run(tmp_path, argv):
    """After its held imports a command imports no module from outside the package: a stop
    that lands while a compiled module starts (SciPy's, Pillow's) becomes that module's
    ImportError ("initialization failed") and the command ended with status 1 and a
    traceback instead of 130; so everything a run, its design and its figures import is
    imported while stops are held (``RUNNING``, ``DRAWING``)."""
    done = subprocess.run([sys.executable, "-c", LATE, *argv], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    late = [line for line in done.stdout.splitlines() if line.startswith("late:")]
    assert late == ["late:"], done.stdout
