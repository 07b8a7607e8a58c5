"""The command line: subcommands, reports, benchmarks (top layer: only ``__main__`` imports it)."""

__all__ = ["arguments", "bench", "bench_mujoco", "cli", "commands", "entry", "needs", "report"]
