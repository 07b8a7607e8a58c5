"""The command line and the runs it makes: subcommands, the paper's experiment,
reports and benchmarks. The top of the data flow; nothing imports it but ``__main__``.
"""

__all__ = ["arguments", "bench", "bench_mujoco", "cli", "commands", "entry", "needs", "report"]
