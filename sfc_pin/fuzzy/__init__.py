"""The sectorial fuzzy controllers: memberships, rules and eq. (8), the bank Phi and its TOML form,
the exact sectorial check and V of eq. (5); of the package, needs only its errors and kernels."""

__all__ = ["bank", "config", "lyapunov", "membership", "rules", "sectorial", "sectorial_report",
           "simpful_reference"]
