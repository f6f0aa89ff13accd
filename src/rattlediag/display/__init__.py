"""Plots (the only place that imports matplotlib).

Plot functions take results or arrays plus ``ax=None``, return the ``Axes`` and
label axes with units. ``save(fig, path)`` writes a PNG atomically.
"""

from ._common import new_figure, save

__all__ = ["new_figure", "save"]
