"""Compiled state shared by the per-tick kernels: named fields packed into flat buffers."""

from voabench.kernel.layout import Field, Packed, view1, view2, view3

__all__ = ["Field", "Packed", "view1", "view2", "view3"]
