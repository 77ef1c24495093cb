"""ocp.verification: a candidate orbit counts only when stable with the margin and reached from rest."""
import math
from types import SimpleNamespace

import pytest

from ocp.verification import judge, relative_gap


def _floquet(modulus):
    return SimpleNamespace(max_modulus=modulus, stable=modulus < 1)


def _transient(L, PL, status="ok"):
    return SimpleNamespace(L=L, PL=PL, status=status, success=status == "ok")


def test_judge_accepts_a_stable_orbit_its_transient_reaches():
    v = judge(1.0, 0.30, 1e-9, _floquet(0.5), _transient(1.004, 0.301), 0.02, 0.01)
    assert v.accepted and v.verdict == "accepted" and v.residual == 1e-9


@pytest.mark.parametrize("modulus, transient, words", [
    (1.5, _transient(1.0, 0.3), ["unstable", "1.5"]),
    (0.985, _transient(1.0, 0.3), ["unstable", "0.98"]),  # inside the unit circle, not the margin
    (0.5, _transient(0.957, 0.3), ["lands elsewhere", "4.3 %"]),
    (0.5, _transient(1.0, 0.31), ["lands elsewhere", "PL"]),
    (0.5, _transient(math.nan, math.nan, "failed: left the model's range"), ["left the model's range"]),
    (None, _transient(1.0, 0.3), ["no Floquet"]),
])
def test_judge_rejects_with_the_reason(modulus, transient, words):
    v = judge(1.0, 0.30, 1e-9, None if modulus is None else _floquet(modulus), transient, 0.02, 0.01)
    assert not v.accepted and v.verdict.startswith("rejected: ")
    for w in words:
        assert w in v.verdict


def test_relative_gap():
    assert relative_gap(1.01, 1.0) == pytest.approx(0.01)
    assert relative_gap(0.0, 0.0) == 0.0
    assert relative_gap(-0.5, -1.0) == pytest.approx(0.5)  # relative to |b|
    assert math.isnan(relative_gap(math.nan, 1.0))  # a nan never passes a "gap <= tol" test


# --- VerificationOptions: the one home of how a reported point is verified ----------------------
def test_verification_options_validate_and_judge_as_the_function_does():
    from ocp.verification import VerificationOptions

    for bad, name in ((dict(stability_margin=1.0), "stability_margin"),
                      (dict(stability_margin=-0.1), "stability_margin"),
                      (dict(transient_rtol=0.0), "transient_rtol"), (dict(refine_tol=math.nan), "refine_tol"),
                      (dict(transient="40 wingbeats"), "transient")):
        with pytest.raises(ValueError, match=f"VerificationOptions.{name}"):
            VerificationOptions(**bad)
    vo = VerificationOptions(stability_margin=0.6, transient_rtol=0.01)
    v = vo.judge(1.0, 0.30, 1e-9, _floquet(0.5), _transient(1.004, 0.301))
    assert not v.accepted and "unstable (max |mu| = 0.5 > 0.4)" in v.verdict
    assert v == judge(1.0, 0.30, 1e-9, _floquet(0.5), _transient(1.004, 0.301), 0.6, 0.01)


def test_the_check_transient_is_measured_by_its_holders_analysis():
    from ocp.analysis import Analysis
    from ocp.optimize.baseline import GANelderMeadOptions
    from ocp.optimize.options import StiffnessOptions
    from ocp.simulate.shooting import ShootingOptions
    from ocp.verification import VerificationOptions

    an = Analysis(fourier_basis="sin", lift_wings=1)
    none = VerificationOptions()
    assert none.measured_by(an) is none  # the method's own transient: nothing to measure yet
    filled = none.measured_by(an, ShootingOptions())
    assert filled.transient == ShootingOptions(analysis=an) and filled.measured_by(an) is filled
    # the collocation optimizer runs the paper's transient; the GA its evaluations' unless given one
    stiff = StiffnessOptions(analysis=an)
    assert stiff.verification.transient == ShootingOptions(n_wingbeats=40, n_average=10, analysis=an)
    ga = GANelderMeadOptions(shooting=ShootingOptions(n_wingbeats=6, n_average=2, analysis=an))
    assert ga.verification.transient is None
    given = GANelderMeadOptions(shooting=ShootingOptions(analysis=an),
                                verification=VerificationOptions(transient=ShootingOptions(n_wingbeats=60)))
    assert given.verification.transient == ShootingOptions(n_wingbeats=60, analysis=an)
    # the run record holds the verification as one entry
    d = stiff.as_dict()
    assert "stability_margin" not in d and d["verification"]["transient"]["n_wingbeats"] == 40


@pytest.mark.parametrize("owner", ["StiffnessOptions", "GANelderMeadOptions", "CMAESOptions", "IdentifyOptions"])
def test_the_verification_settings_have_one_home(owner):
    from ocp.identify import IdentifyOptions
    from ocp.optimize.baseline import GANelderMeadOptions
    from ocp.optimize.cmaes import CMAESOptions
    from ocp.optimize.options import StiffnessOptions
    from ocp.verification import VerificationOptions

    cls = dict(StiffnessOptions=StiffnessOptions, GANelderMeadOptions=GANelderMeadOptions, CMAESOptions=CMAESOptions,
               IdentifyOptions=IdentifyOptions)[owner]
    assert cls(verification=VerificationOptions(stability_margin=0.1)).verification.stability_margin == 0.1
    for flat in ("stability_margin", "transient_rtol"):  # the settings live in verification only
        with pytest.raises(TypeError):
            cls(**{flat: 0.1})
        assert not hasattr(cls(), flat)
