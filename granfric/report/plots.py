"""Plots of analysis results, rendered to bytes (matplotlib, Agg)."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from granfric.model.params import ParameterError

__all__ = ["figure_bytes", "hopf_curve_plot", "l1_curve_plot", "pyplot"]

#: resolution of the rendered figures (dots per inch)
DPI = 120


def pyplot():
    """``matplotlib.pyplot`` on the non-interactive Agg backend: the one place the report layer selects it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _format(fig, path_or_format: str | Path) -> str:
    """A format name matplotlib knows (``"png"``, ``"svg"``, ...), else the file suffix, else ``"png"``."""
    text = str(path_or_format)
    if text.lower() in fig.canvas.get_supported_filetypes():
        return text.lower()
    return Path(text).suffix.lstrip(".").lower() or "png"


def figure_bytes(fig, path_or_format: str | Path = "png", *, dpi: int = DPI, close: bool = False) -> bytes:
    """The rendered figure ``fig`` in the format named by a file suffix (or a format name).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path_or_format : str or Path
        A format name (``"png"``, ``"pdf"``, ...) or the path the bytes are meant
        for, whose suffix names the format (PNG without a suffix).
    dpi : int
        Resolution.
    close : bool
        Close ``fig`` afterwards, also when rendering fails.

    Raises
    ------
    ParameterError
        For a format matplotlib cannot write (the message names the path).
    """
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format=_format(fig, path_or_format), dpi=dpi)
    except ValueError as exc:
        raise ParameterError(f"cannot write a figure to {str(path_or_format)!r}: {exc}") from None
    finally:
        if close:
            pyplot().close(fig)
    return buf.getvalue()


_COLOURS = {"subcritical": "tab:red", "supercritical": "tab:blue", "degenerate": "tab:gray",
            "undecided": "tab:orange"}


def hopf_curve_plot(curve, bautin, path: str, title: str) -> bytes:
    """k*(V) coloured by the sign of l1, with the Bautin points; rendered for ``path``'s format."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.2))
    try:
        for lab, col in _COLOURS.items():
            sel = curve.criticality == lab
            if np.any(sel):
                y = np.where(sel, curve.k_star, np.nan)
                ax.plot(curve.V, y, color=col, lw=2, label=lab)
        if bautin:
            ax.plot([b.V for b in bautin], [b.k_star for b in bautin], "k*", ms=11, label="Bautin (l1 = 0)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("V (m/s)")
        ax.set_ylabel("k* (N/m)")
        ax.set_title(title)
        ax.legend()
        return figure_bytes(fig, path)
    finally:
        plt.close(fig)


def l1_curve_plot(curve, bautin, path: str, title: str) -> bytes:
    """|l1| along k*(V) on log axes, coloured by criticality, the Bautin velocities marked; rendered for ``path``."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.6))
    try:
        for lab, col in _COLOURS.items():
            sel = curve.criticality == lab
            if np.any(sel):
                ax.plot(curve.V, np.where(sel, np.abs(curve.l1), np.nan), color=col, lw=2, label=lab)
        for i, b in enumerate(bautin):
            ax.axvline(b.V, color="k", ls=":", lw=1, label="Bautin V (l1 = 0)" if i == 0 else None)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("V (m/s)")
        ax.set_ylabel("|l1| (SI state units)")
        ax.set_title(title)
        ax.legend(fontsize=8)
        fig.tight_layout()
        return figure_bytes(fig, path)
    finally:
        plt.close(fig)
