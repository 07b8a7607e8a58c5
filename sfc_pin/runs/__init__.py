"""One run, described once: its description (:class:`~sfc_pin.runs.spec.RunSpec`), its
preparation, its execution and its verdict."""

__all__ = ["execute", "gain_search", "inputs", "paper", "prepare", "spec", "verdict"]
