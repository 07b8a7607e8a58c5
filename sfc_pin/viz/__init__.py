"""What a person looks at: matplotlib figures and the meshcat views, reading results
and robots (imported only when used; extra ``viz``).
"""

__all__ = [
    "bank_plot", "meshcat_server", "plots", "scene", "viewer"
]
