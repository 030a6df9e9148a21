"""Figures of sweeps and fits (matplotlib, PNG and PDF): :func:`write_figures` draws them all.

Submodules: ``style`` (look, data grouping, saving), ``curves`` (mu(I), phi(I)), ``parity``
(model vs data), ``scaling`` (scaling laws and the mu prediction), ``report`` (all of them).
"""

from granmix.figures.report import FIGURES, write_figures

__all__ = ["FIGURES", "write_figures"]
