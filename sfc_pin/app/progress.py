"""Progress of a long simulation on the terminal: what the commands pass to ``simulate``."""

from __future__ import annotations

import sys
import time

__all__ = ["StderrProgress"]


class StderrProgress:
    """``progress(done, total)`` printing a percentage on stderr, only once a run has lasted
    more than a second (durations [s])."""

    def __init__(self) -> None:
        self.start = time.perf_counter()
        self.shown = False
        self.last = self.start

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter()
        if done >= total:
            if self.shown:
                print(f"\r  simulated in {now - self.start:.1f} s   ", file=sys.stderr,
                      flush=True)
            self.start, self.shown = now, False  # ready for the next run
            return
        if now - self.start > 1.0 and now - self.last > 0.5:
            self.last = now
            self.shown = True
            print(f"\r  simulating {100.0 * done / total:5.1f} %", end="", file=sys.stderr,
                  flush=True)
