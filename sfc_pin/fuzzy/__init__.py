"""The sectorial fuzzy controllers: memberships, rule base and eq. (8), the bank Phi, its TOML form,
the exact sectorial-property check and V of eq. (5). Depends on nothing else in the package but its
errors and kernels."""

__all__ = ["bank", "config", "lyapunov", "membership", "rules", "sectorial", "sectorial_report",
           "simpful_reference"]
