"""Figures in the style of the paper's Figs. 2-7, drawn with matplotlib (Agg, no display)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

#: Labels of the plotted signals.
LABELS = {"x1": "$x_1$", "x2": "$x_2$", "u": "$u$", "epsv_hat": r"$\hat\varepsilon_v$",
          "vartheta_hat": r"$\hat\vartheta$", "theta_hat_norm": r"$\|\hat\Theta\|$",
          "r": "$r$", "zeta": r"$\zeta$"}

_BANDS = {"x1": ("b1_lower", "b1_upper"), "x2": ("b2_lower", "b2_upper")}


def save_figure(figure: plt.Figure, path: Path) -> Path:
    """Write ``figure`` as a PNG (folders created) and close it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.tight_layout()
    # the number of axes travels in the PNG's text chunk, for tools and tests that check it
    figure.savefig(path, dpi=110, metadata={"Axes": str(len(figure.axes))})
    plt.close(figure)
    return path


def _state_axes(axes: plt.Axes, runs: Mapping[str, np.ndarray], state: str) -> None:
    """One state of several runs with the bands (of the first run) and, for x1, x_d."""
    first = next(iter(runs.values()))
    lower, upper = _BANDS[state]
    axes.plot(first["time"], first[lower], "k--", linewidth=1, label="bands")
    axes.plot(first["time"], first[upper], "k--", linewidth=1)
    if state == "x1":
        axes.plot(first["time"], first["x_d"], "k:", linewidth=1.2, label="$x_d$")
    for label, data in runs.items():
        axes.plot(data["time"], data[state], linewidth=1.1, label=label)
    axes.set_xlabel("t [s]")
    axes.set_ylabel(LABELS[state])
    axes.legend(loc="best", fontsize="small")
    axes.grid(alpha=0.3)


def state_figure(runs: Mapping[str, np.ndarray], state: str, path: Path, title: str) -> Path:
    """Figs. 2-5: x1 or x2 of several runs, with the bands (and x_d)."""
    figure, axes = plt.subplots(figsize=(7, 4))
    _state_axes(axes, runs, state)
    axes.set_title(title)
    return save_figure(figure, path)


def signals_figure(runs: Mapping[str, np.ndarray], names: tuple[str, ...], path: Path,
                   title: str) -> Path:
    """Figs. 6-7: one axes per signal, every run in each."""
    figure, axes_list = plt.subplots(len(names), 1, figsize=(7, 2.4 * len(names)), sharex=True)
    for axes, name in zip(np.atleast_1d(axes_list), names, strict=True):
        for label, data in runs.items():
            axes.plot(data["time"], data[name], linewidth=1.1, label=label)
        axes.set_ylabel(LABELS.get(name, name))
        axes.grid(alpha=0.3)
        axes.legend(loc="best", fontsize="small")
    np.atleast_1d(axes_list)[-1].set_xlabel("t [s]")
    figure.suptitle(title)
    return save_figure(figure, path)


def run_figure(data: np.ndarray, path: Path, title: str) -> Path:
    """One run: x1 and x2 with their bands, and u."""
    figure, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    _state_axes(a1, {"x1": data}, "x1")
    _state_axes(a2, {"x2": data}, "x2")
    a3.plot(data["time"], data["u"], linewidth=0.8)
    a3.set_ylabel(LABELS["u"])
    a3.set_xlabel("t [s]")
    a3.grid(alpha=0.3)
    figure.suptitle(title)
    return save_figure(figure, path)
