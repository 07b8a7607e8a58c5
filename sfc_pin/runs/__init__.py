"""One run: its :class:`~sfc_pin.runs.spec.RunSpec`, preparation, execution and verdict."""

__all__ = ["execute", "gain_search", "inputs", "paper", "prepare", "spec", "verdict"]
