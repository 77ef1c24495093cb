"""ocp.periodic.base: the contract a transcription fulfils is enough for the periodic problem."""
from dataclasses import dataclass

import numpy as np
import pytest

from ocp.periodic.base import Discretized, Transcription
from ocp.periodic.collocation import Collocation
from ocp.periodic.multiple_shooting import MultipleShooting
from ocp.periodic.problem import PeriodicProblem

from tests.ocp._oscillator import linear_model, means

P = dict(k_s=30.0, k_r=12.0, k_d=200.0, C_in=20.0)


@dataclass(frozen=True)
class Trapezoid(Transcription):
    """A transcription written against the contract alone: trapezoidal rule on a uniform mesh."""

    n_intervals: int = 64

    def declare(self, w, n_x):
        w.add("X", (n_x, self.n_intervals))

    def discretize(self, model, blocks, p):
        N, h = self.n_intervals, 1.0 / self.n_intervals
        X = blocks["X"]
        cons, integral = [], 0
        none = model.ode.sx_in(2)
        for k in range(N):
            xa, xb = X[:, k], X[:, (k + 1) % N]
            fa = model.ode(k * h, xa, none, p, none)
            fb = model.ode((k + 1) * h, xb, none, p, none)
            cons.append((f"trapezoid[{k}]", xb - xa - h / 2 * (fa[0] + fb[0]), 0.0, 0.0))
            integral = integral + h / 2 * (fa[2] + fb[2])
        t_nodes = np.arange(N) * h

        def guess(x_of_t, pv):
            return {"X": x_of_t(t_nodes)}

        def trajectory(values, t):
            Xv = np.asarray(values["X"], float)
            ext, text = np.hstack([Xv, Xv[:, :1]]), np.append(t_nodes, 1.0)
            return np.array([np.interp(np.mod(t, 1.0), text, row) for row in ext])

        return Discretized(constraints=cons, integrals=integral, x0=X[:, 0], t0=0.0, points=X, state_blocks=("X",),
                           guess=guess, trajectory=trajectory, start=lambda values: 0.0, lbx={}, ubx={})

    def describe(self):
        return dict(method="trapezoid", n_intervals=self.n_intervals)


def test_the_methods_are_transcriptions():
    assert isinstance(Collocation(4, 3), Transcription) and isinstance(MultipleShooting(1), Transcription)
    assert Collocation(4, 3).hessian is None and MultipleShooting(1).hessian == "limited-memory"


def test_a_transcription_must_provide_the_whole_contract():
    class Half(Transcription):
        def describe(self):
            return {}

    with pytest.raises(TypeError, match="abstract"):
        Half()


def test_a_new_transcription_needs_nothing_but_the_contract():
    # the trapezoidal rule is second order: its cycle means approach the closed form at h^2
    model = linear_model()
    lift, power = means(*P.values(), model.c)
    errors = []
    for n in (32, 64):
        res = PeriodicProblem(model).transcribe(Trapezoid(n)).solve(**P, guess="harmonic", check=False)
        assert res.success, res.status
        assert res.transcription == {"method": "trapezoid", "n_intervals": n}
        errors.append(abs(res.mean_lift / lift - 1))
    assert errors[1] < 2e-2 and 3.5 < errors[0] / errors[1] < 4.5  # 4: second order
