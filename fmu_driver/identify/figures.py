"""Paper-style figures (seed Figs. 6-8) from an ``identify pitch`` report; matplotlib is optional."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DataError


def _plt():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise DataError("figures need matplotlib: pip install 'fmu-driver[figures]'") from None
    return plt


def figure6(report: dict, path: str | Path) -> None:
    """VAF per trial: per-trial fits (crosses) and the fixed set (circles)."""
    plt = _plt()
    trials = [t["trial"] for t in report["trials"]]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(trials, [t["vaf"][0] for t in report["trials"]], "x", ms=8, label="separate parameters")
    if "fixed_set" in report:
        ax.plot(trials, report["fixed_set"]["vaf"], "o", mfc="none", label="fixed parameters")
    ax.set(xlabel="trial", ylabel="VAF [%]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def figure7(t: np.ndarray, u_exp: dict, u_model: dict, path: str | Path) -> None:
    """Reconstructed vs modelled control for chosen trials (e.g. best and worst): dicts trial -> array."""
    plt = _plt()
    fig, axes = plt.subplots(len(u_exp), 1, figsize=(7, 2.5 * len(u_exp)), squeeze=False)
    for ax, k in zip(axes[:, 0], u_exp):
        ax.plot(t, u_exp[k], label="reconstructed")
        ax.plot(t, u_model[k], "--", label="model")
        ax.set(title=f"trial {k}", xlabel="time [s]", ylabel="u [rad]")
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def figure8(report: dict, path: str | Path) -> None:
    """Parameters per trial, fixed set as horizontal lines."""
    plt = _plt()
    names = list(report["trials"][0]["params"])
    names = [n for n in names if n != "V_a"]
    trials = [t["trial"] for t in report["trials"]]
    fig, axes = plt.subplots(2, (len(names) + 1) // 2, figsize=(12, 5), squeeze=False)
    for ax, n in zip(axes.ravel(), names):
        ax.plot(trials, [t["params"][n] for t in report["trials"]], "x")
        if "fixed_set" in report:
            ax.axhline(report["fixed_set"]["params"][n], color="k", lw=0.8)
        if n in ("q_delta", "V_e", "V_omega", "W"):
            ax.set_yscale("log")
        ax.set(title=n, xlabel="trial")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
