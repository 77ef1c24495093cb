"""The figures of the validation against Ke et al. 2021 (``studies.validate``).

Each function draws one figure from rows already computed (``studies.validation``), writes it
as a PNG through ``studies.atomic.save_figure`` and returns the ``matplotlib.figure.Figure``
(object API: no backend, nothing left open).
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies import validation as v
from studies import validation_data as vd
from studies.atomic import save_figure


def plot_peer(peer, path):
    """Ke et al.'s Fig. 6a beside ours: peak pitch [deg] against hinge stiffness [uN um/rad].

    ``peer`` holds the rows of ``studies.validation.peer_reproduction``; those whose quantity
    starts with "Fig. 6a" are drawn. Returns the saved figure.
    """
    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    pts = [r for r in peer if r["quantity"].startswith("Fig. 6a")]
    ax.plot([r["k_h_uN_um"] for r in pts], [r["reference"] for r in pts], "ko", label="Ke et al. 2021, Fig. 6a")
    ax.plot([r["k_h_uN_um"] for r in pts], [r["ours"] for r in pts], "r.-", label="ours, configured like Ke et al.")
    ax.set_xlabel("hinge stiffness [uN um/rad]")
    ax.set_ylabel("peak pitch [deg]")
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path)
    return fig


def plot_scan(scans, target, path):
    """The first pitch harmonic [deg] against hinge stiffness [uN um/rad], one panel per pitch
    axis and one line per form, beside the measured ``target`` [deg] and Ke et al.'s hinge.

    ``scans`` holds rows with ``axis``, ``form``, ``k_h_uN_um`` and ``A_psi1_deg_ours``.
    Returns the saved figure.
    """
    df = pd.DataFrame(scans)
    axes_names = list(dict.fromkeys(df.axis))
    fig = Figure(figsize=(6 * len(axes_names), 4.5))
    axs = fig.subplots(1, len(axes_names), squeeze=False, sharey=True)
    for ax, name in zip(axs[0], axes_names):
        for form, g in df[df.axis == name].groupby("form", sort=False):
            ax.semilogx(g.k_h_uN_um, g.A_psi1_deg_ours, ".-", label=form)
        ax.axhline(target, color="k", ls="--", label="measured")
        ax.axvline(vd.hinge_stiffness() * 1e12, color="0.6", ls=":", label="Ke et al.'s hinge")
        ax.set_title(f"pitch axis: {name}", fontsize=9)
        ax.set_xlabel("hinge stiffness [uN um/rad]")
    axs[0, 0].set_ylabel("first pitch harmonic [deg]")
    axs[0, -1].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)
    return fig


def plot_measured(orbits, path):
    """The measured stroke and pitch [deg] over one wingbeat beside each form's calibrated pitch.

    ``orbits`` maps ``(axis, form)`` to an orbit with ``t`` [wingbeats] and ``x`` [rad]; only
    those about the leading edge (``studies.validation.AXES[1]``) are drawn. Returns the saved
    figure.
    """
    m = vd.measured_series()
    t = np.linspace(0, 1, 401)
    fig = Figure(figsize=(7, 4.5))
    ax = fig.subplots()
    ax.plot(t, np.degrees(m["phi"](t)), color="0.5", lw=1, label="stroke (measured)")
    ax.plot(t, np.degrees(m["psi"](t)), "k", lw=2.5, label="pitch (measured)")
    for (axis, form), o in orbits.items():
        if axis == v.AXES[1][0]:
            ax.plot(o.t, np.degrees(o.x[2]), lw=1, label=form)
    ax.set_xlabel("t [wingbeats]")
    ax.set_ylabel("angle [deg]")
    ax.set_title("Ke et al.'s wing about its leading edge, each form calibrated to the measured amplitude", fontsize=9)
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    save_figure(fig, path)
    return fig
