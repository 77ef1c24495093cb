"""The figures of the parameter identification (``studies.identify``): fitted wingbeats, profiles.

Each function draws one figure from a fit already made (``ocp.identify``), writes it as a PNG
through ``studies.atomic.save_figure`` and returns the ``matplotlib.figure.Figure`` (object
API: no backend, nothing left open).
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from studies.atomic import save_figure


def plot_wingbeats(fit, targets, path):
    """phi, theta, psi [deg] of each fitted orbit (one column per target) beside its target.

    The target's amplitudes are drawn about the orbit's mean with +-sigma shaded, its deviation
    extremes as lines. ``fit`` is an ``ocp.identify`` fit (its ``orbits``), ``targets`` the
    targets it was fitted to. Returns the saved figure.
    """
    n = max(1, len(fit.orbits))
    fig = Figure(figsize=(3.6 * n, 7))
    axes = fig.subplots(3, n, sharex=True, squeeze=False)
    rows = (("phi", 0, "stroke"), ("theta", 1, "deviation"), ("psi", 2, "rotation"))
    for j, o in enumerate(fit.orbits):
        t = next(tt for tt in targets if tt.name == o.target)
        tt = o.t - o.t[0]
        for i, (name, row, word) in enumerate(rows):
            ax = axes[i, j]
            y = np.degrees(o.x[row])
            ax.plot(tt, y, lw=1.8, label="fitted orbit")
            mid = 0.5 * (y.max() + y.min())
            amp = t.feature(f"{word}_amp_deg")
            if amp is not None:
                for s in (1, -1):
                    ax.axhline(mid + s * amp.value, color="k", ls="--", lw=0.9,
                               label="target amplitude (about the mean)" if s == 1 else None)
                    ax.axhspan(mid + s * amp.value - amp.sigma, mid + s * amp.value + amp.sigma, color="k", alpha=0.08)
            for key, style in (("deviation_max_deg", ":"), ("deviation_min_deg", ":")):
                ft = t.feature(key)
                if ft is not None and name == "theta":
                    ax.axhline(ft.value, color="r", ls=style, lw=0.9, label=key.replace("_deg", ""))
            if i == 0:
                ax.set_title(f"{o.target}: L {o.L:.3g}, PL {o.PL:.3g}\n{o.verdict[:40]}", fontsize=8)
            if j == 0:
                ax.set_ylabel(f"{name} [deg]")
            if i == 2:
                ax.set_xlabel("t - t0 [wingbeats]")
            ax.legend(fontsize=6)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return fig


def plot_profiles(profiles: dict, path):
    """The profile of each quantity: Delta chi^2 against its value, with the 95 % level (3.84).

    ``profiles`` maps a quantity's name to its profile (``grid``, ``chi2``, ``best``,
    ``verdict``). Returns the saved figure.
    """
    n = max(1, len(profiles))
    fig = Figure(figsize=(3.4 * n, 3.2))
    axes = fig.subplots(1, n, squeeze=False)
    for ax, (name, pr) in zip(axes[0], profiles.items()):
        ax.plot(pr.grid, pr.chi2 - pr.best, "o-")
        ax.axhline(3.84, color="k", ls="--", lw=0.8, label="95 % (3.84)")
        ax.set_xlabel(name)
        ax.set_ylabel("Delta chi^2")
        ax.set_title(pr.verdict[:45], fontsize=7)
        ax.legend(fontsize=6)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return fig
