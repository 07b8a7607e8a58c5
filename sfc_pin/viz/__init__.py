"""What a person looks at: matplotlib figures and the meshcat views, reading results
and robots (imported only when used; extra ``viz``). The views: docs/viewer.md.
"""

__all__ = ["bank_plot", "framing", "hud", "meshcat_kit", "meshcat_server", "parts", "paths",
           "plots", "scene", "viewer"]
