"""Figures.  The only package that imports matplotlib (with the non-interactive Agg backend), one module per job.

May import every layer up to :mod:`lineanalog.analysis`; never reports or commands.
"""

from __future__ import annotations

__all__ = ["pyplot", "plain"]


def pyplot():
    """matplotlib.pyplot with the Agg backend, imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plain(text) -> str:
    r"""``text`` drawn as written.  matplotlib reads a text with two ``$`` as mathtext (a title such as
    ``cost $\alpha^{$`` fails to draw at all), so every text taken from a netlist or a data file (titles, vessel,
    node and site names, file names) goes through here: each ``$`` is escaped, and is drawn as a dollar sign.  Tabs
    and carriage returns, which no font draws, become spaces.

    >>> plain("US$ 5 and $10")
    'US\\$ 5 and \\$10'
    """
    return str(text).replace("$", r"\$").replace("\t", " ").replace("\r", " ")
