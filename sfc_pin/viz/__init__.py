"""matplotlib figures and meshcat views, imported only when used (extra ``viz``; docs/viewer.md)."""

__all__ = ["bank_plot", "framing", "hud", "meshcat_kit", "meshcat_server", "parts", "paths",
           "plots", "scene", "viewer"]
