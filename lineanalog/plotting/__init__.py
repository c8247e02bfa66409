"""Figures.  The only package that imports matplotlib (with the non-interactive Agg backend), one module per job.

May import every layer up to :mod:`lineanalog.analysis`; never reports or commands.
"""

from __future__ import annotations

__all__ = ["pyplot"]


def pyplot():
    """matplotlib.pyplot with the Agg backend, imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
