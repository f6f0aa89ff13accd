"""Shared matplotlib set-up: Agg backend, atomic PNG output."""

from __future__ import annotations

from pathlib import Path


def pyplot():
    """matplotlib.pyplot on the Agg backend (no screen needed)."""
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg", force=True)
        except Exception:  # pragma: no cover
            pass
    import matplotlib.pyplot as plt

    return plt


def new_figure(nrows: int = 1, ncols: int = 1, *, figsize=(8.0, 4.5), **kw):
    """A new figure and its axes."""
    plt = pyplot()
    fig, ax = plt.subplots(nrows, ncols, figsize=figsize, constrained_layout=True, **kw)
    return fig, ax


def save(fig, path: str | Path, *, dpi: int = 110) -> Path:
    """Save ``fig`` as PNG atomically and close it."""
    from .._files import atomic_path

    plt = pyplot()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format="png")
    finally:
        plt.close(fig)
    return Path(path)
