"""The peer model of Ke, Zhang, Shi & Chen (2021) (studies/data/ke2021/, tests/studies/_ke2021_reference.py).

The tables must parse and name their source, the hinge and planform numbers must follow from
the constants the way the peer's MATLAB code computes them, the stroke must be the peer's
``stroke_exp``, and our RK4 of the peer's pitch ODE must reproduce the peer's reported peak
pitch and Fig. 6a.
"""
import math

import numpy as np
import pytest

from . import _ke2021_reference as ke

CITATION = ("Ke, Zhang, Shi & Chen (2021)", "Aerospace Science and Technology 110:106474", "xijunke/phase_shift")
HEADERS = {
    "measured_kinematics.csv": ["angle", "harmonic", "cos_deg", "sin_deg"],
    "fig6a_pitch_vs_hinge.csv": ["k_h_uN_um_per_rad", "psi_peak_deg"],
    "parameters.csv": ["name", "value", "unit", "source_variable", "note"],
    "planform.csv": ["r_hat", "chord_hat", "le_hat", "le_hat_physical", "le_hat_physical_axis"],
}
SOURCE_FILES = {
    "measured_kinematics.csv": ["Euler_Motion_Eq6_fruitfly_4itemTorq2_1.m", "stroke_exp", "psi_exp", "Muijres"],
    "fig6a_pitch_vs_hinge.csv": ["Peak_value_psi_sim_to_ stiffness_coeff_pitch_hinge.fig",
                                 "pitch_hinge_rigid_coefficients.m", "wing_shape_fruitfly_nine"],
    "parameters.csv": ["Euler_Motion_Eq6_fruitfly_4itemTorq2_1.m", "wing_shape_fruitfly_sixteen_1.m",
                       "wing_shape_fruitfly_nine.m", "COP_Ycpnd2_fruitfly3.m"],
    "planform.csv": ["wing_shape_fruitfly_sixteen_1.m", "yr_leadnd", "COP_Ycpnd2_fruitfly3.m"],
}


@pytest.fixture(scope="module")
def params():
    return ke.parameters()


@pytest.fixture(scope="module")
def run():
    return ke.peer_pitch()


def _planform():
    rows = ke.read_table("planform.csv")[1]
    return {k: np.array([float(r[k]) for r in rows]) for k in HEADERS["planform.csv"]}


def _simpson(y, x):
    h = x[1] - x[0]
    return h / 3 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum())


@pytest.mark.parametrize("name", ke.FILES)
def test_tables_parse_and_name_their_source(name):
    comments, rows = ke.read_table(name)
    text = "\n".join(comments)
    for needle in CITATION + tuple(SOURCE_FILES[name]):
        assert needle in text, f"{name}: its comments do not name {needle!r}"
    assert list(rows[0].keys()) == HEADERS[name]
    numeric = [k for k in HEADERS[name] if k not in ("angle", "name", "unit", "source_variable", "note")]
    values = np.array([[float(r[k]) for k in numeric] for r in rows])
    assert np.all(np.isfinite(values))


def test_table_shapes(params):
    rows = ke.read_table("measured_kinematics.csv")[1]
    for angle, n in (("phi", 4), ("psi", 8)):
        a, b = ke.fourier_coefficients(angle)
        assert len(a) == n + 1 and b[0] == 0.0
        assert sorted(int(r["harmonic"]) for r in rows if r["angle"] == angle) == list(range(n + 1))
    assert len(ke.read_table("fig6a_pitch_vs_hinge.csv")[1]) == int(params["fig6a_n"]) == 13
    pf = _planform()
    np.testing.assert_allclose(pf["r_hat"], np.linspace(0, 1, 201), atol=1e-15)
    for row in ke.read_table("parameters.csv")[1]:
        assert row["unit"] and row["source_variable"], row["name"]


def test_run_settings_are_recorded():
    text = "\n".join(ke.read_table("measured_kinematics.csv")[0])
    for needle in ("-x(:,1)", "0.0052824335", "5*T", "-6.5669e-10", "-1.8709e3", "1185.6", "188.7"):
        assert needle in text
    p = ke.parameters()
    assert (p["t_start"], p["n_periods"], p["psi_init"], p["dpsi_init"]) == (0.0052824335, 5, -6.5669e-10, -1870.9)
    assert p["omega"] == pytest.approx(2 * math.pi * p["f"], abs=0.05)   # the peer rounds w to 1185.6


def test_hinge_stiffness(params):
    k_h = ke.hinge_stiffness(params)
    assert k_h == pytest.approx(2281, abs=1)
    assert k_h == pytest.approx(params["k_h"], rel=1e-14)
    f_n = math.sqrt(k_h / ke.inertia_denominator(params)) / (2 * math.pi)
    assert f_n == pytest.approx(params["f_n"], rel=1e-12)
    assert f_n == pytest.approx(334.0489, abs=5e-5)                     # the peer's comment f_n =334.0489
    assert params["lambda"] == pytest.approx(1.7703, abs=5e-5)          # and lambda =1.7703
    assert "70.6746" in next(r["note"] for r in ke.read_table("parameters.csv")[1] if r["name"] == "psi_max_reported")


# The numbers printed in the peer's comments, at their printed precision.
PEER_COMMENTS = {"F_ndTrans": 0.46392, "M_xaercoeff": 6.0385e-3, "Z_rnd": 0.14016, "M_xrdcoeff": 1.5848e-4,
                 "F_ndRot": 0.74851, "M_xRotcoeff": 0.0029, "I_xzam": -0.001245, "I_xxam": 0.0002508,
                 "I_xzam_sixteen": 0.002, "I_xxam_sixteen": 0.00062892}


def test_lumped_coefficients(params):
    ours = ke.lumped_coefficients(params)
    for name, value in ours.items():
        assert value == pytest.approx(params[name], rel=1e-12), name
    for name, printed in PEER_COMMENTS.items():
        digits = len(f"{printed:e}".split("e")[0].rstrip("0").replace("-", "").replace(".", "")) or 1
        assert float(f"{ours[name]:.{digits - 1}e}") == pytest.approx(printed, rel=1e-9), (name, ours[name])
    assert params["I_den"] == pytest.approx(params["I_xx"] + params["k_am"] * params["I_xxam"], rel=1e-14)
    physical = ke.lumped_coefficients(params, leading_edge="physical")
    for name in ("Y0", "Z_rnd", "I_xzam", "I_xxam"):
        assert physical[name] == pytest.approx(params[f"{name}_physical"], rel=1e-12), name


def test_planform_is_their_polynomials(params):
    pf = _planform()
    r = pf["r_hat"]
    poly = lambda prefix: np.array([params[f"{prefix}{k}"] for k in range(7)])
    np.testing.assert_allclose(pf["chord_hat"], np.polynomial.polynomial.polyval(r, poly("chord_poly_c")), atol=1e-13)
    le_mm = poly("le_poly_c")
    np.testing.assert_allclose(pf["le_hat"], np.polynomial.polynomial.polyval(r, le_mm) / params["C_avereff"],
                               atol=1e-13)
    x = params["xr"] + r * params["R_wingeff"]
    np.testing.assert_allclose(pf["le_hat_physical"],
                               np.polynomial.polynomial.polyval(x, le_mm) / params["C_avereff"], atol=1e-12)
    np.testing.assert_allclose(pf["le_hat_physical_axis"],
                               pf["le_hat_physical"] - params["x_mod_Root"] / params["C_avereff"], atol=1e-13)
    # the chord is normalized by the mean chord; the 6-digit print differs from the fit by < 1e-4
    assert _simpson(pf["chord_hat"], r) == pytest.approx(1.0, abs=1e-4)
    assert np.max(np.abs(pf["chord_hat"] - np.polynomial.polynomial.polyval(r, poly("chord_poly6_c")))) < 1e-4
    # the root-tip line is the pitch axis only for the physical evaluation: both ends on it there
    assert abs(pf["le_hat_physical_axis"][0]) < 0.005 and abs(pf["le_hat_physical_axis"][-1]) < 0.005
    assert pf["le_hat"][0] == pytest.approx(-0.466, abs=1e-3) and pf["le_hat"][-1] == pytest.approx(0.979, abs=1e-3)


@pytest.mark.parametrize("alpha_deg", [0.0, 30.0, 90.0, -135.0, 180.0])
def test_centre_of_pressure_closed_form(params, alpha_deg):
    """Y_cp(alpha) = Y0 - Y1 d(alpha) equals the peer's span integral, done here on the planform samples."""
    pf = _planform()
    r, le = pf["r_hat"], pf["le_hat"]
    c = np.polynomial.polynomial.polyval(r, [params[f"chord_poly6_c{k}"] for k in range(7)])  # the COP's chord
    a = math.radians(alpha_deg)
    d = params["cop_slope"] * abs(a) / math.pi + params["cop_offset"]
    w = (r + params["xr"] / params["R_wingeff"]) ** 2 * c
    direct = _simpson((le - c * d) * w, r) / _simpson(w, r)
    assert ke.centre_of_pressure(a, params) == pytest.approx(direct, abs=1e-6)


def test_fig6a_stiffnesses(params):
    rows = ke.read_table("fig6a_pitch_vs_hinge.csv")[1]
    k_fig = np.array([float(r["k_h_uN_um_per_rad"]) for r in rows])
    np.testing.assert_allclose(ke.fig6a_stiffnesses(params), k_fig, rtol=1e-8)
    assert np.all(np.diff([float(r["psi_peak_deg"]) for r in rows]) < 0)   # stiffer hinge, smaller pitch


# What the peer's stroke_exp prints for dphi/w and ddphi/w^2 [deg]: (harmonic, cos coefficient, sin coefficient)
PEER_DPHI = [(1, 4.2642, -65.0445), (2, -5.8984, -7.1612), (3, 1.0917, -0.3957), (4, 0.8392, -3.1376)]
PEER_DDPHI = [(1, -65.0445, -4.2642), (2, -14.3224, 11.7968), (3, -1.1871, -3.2751), (4, -12.5504, -3.3568)]
# Rows (t [s], phi [rad], dphi [rad/s], ddphi [rad/s^2]) of the peer's own output, src/stroke_exp_angle_Alpha_1.xlsx
PEER_STROKE_OUTPUT = [
    (5.2824335000000002e-03, 1.2813671693429698e+00, 4.5284475536408678e+01, -2.2805047482899730e+06),
    (1.1063115477810297e-02, 1.0582849281506079e+00, -8.8843213633860921e+02, -1.2795510778214070e+06),
    (1.7798590323691757e-02, -5.5802641751039495e-01, -9.5631966403763204e+02, 8.9936009854983422e+05),
    (2.4864339112422702e-02, -4.8579088801369175e-01, 1.2997819464737142e+03, 1.1100341994682604e+06),
]


def test_stroke_is_the_peers_stroke_exp(params):
    w = params["omega"]
    t = params["t_start"] + np.linspace(0, 1 / params["f"], 97)

    def peer(table, scale):
        return np.radians(sum(a * np.cos(n * w * t) + b * np.sin(n * w * t) for n, a, b in table)) * scale

    phi, dphi, ddphi = ke.stroke(t)
    np.testing.assert_allclose(dphi, peer(PEER_DPHI, w), rtol=0, atol=1e-9 * np.abs(dphi).max())
    np.testing.assert_allclose(ddphi, peer(PEER_DDPHI, w ** 2), rtol=0, atol=1e-9 * np.abs(ddphi).max())
    out = np.array(PEER_STROKE_OUTPUT)
    for k, got in enumerate(ke.stroke(out[:, 0]), start=1):
        np.testing.assert_allclose(got, out[:, k], rtol=1e-12, atol=1e-12)


def test_stroke_derivatives_are_those_of_phi(params):
    h = 1e-7
    t = params["t_start"] + np.linspace(0, 1 / params["f"], 50)
    phi_p, dphi_p, _ = ke.stroke(t + h)
    phi_m, dphi_m, _ = ke.stroke(t - h)
    _, dphi, ddphi = ke.stroke(t)
    np.testing.assert_allclose(dphi, (phi_p - phi_m) / (2 * h), rtol=0, atol=1e-5 * np.abs(dphi).max())
    np.testing.assert_allclose(ddphi, (dphi_p - dphi_m) / (2 * h), rtol=0, atol=1e-5 * np.abs(ddphi).max())


# Rows (t [s], psi_sim [deg]) of the peer's saved ode45 run, src/PassiveRot_angle_Alpha_1.xlsx
PEER_PITCH_OUTPUT = [(6.774455620231092e-03, -46.75732663799181), (1.1732640150127703e-02, -62.581235445872316),
                     (3.035560783397623e-02, 70.43236913988729), (6.147359698675377e-03, -67.12475044817376),
                     (1.9327961145484029e-02, 51.503868429749005), (0.02667450410958391, -8.132768705099522),
                     (0.03177951882061474, 14.695055458512547)]


def test_reference_peak_pitch(params, run):
    print(f"\nreference RK4 peak pitch max(x(:,1)) = {run.psi_max_deg:.4f} deg; peer's comment "
          f"{params['psi_max_reported']} deg; peer's saved run {params['psi_max_saved_run']:.4f} deg")
    assert run.t[0] == params["t_start"]
    assert run.t[-1] == pytest.approx(params["t_start"] + params["n_periods"] / params["f"], rel=1e-14)
    assert run.psi_max_deg == pytest.approx(params["psi_max_reported"], abs=0.5)
    # the run the peer saved: same peak to ode45's default tolerance, same trajectory
    assert run.psi_max_deg == pytest.approx(params["psi_max_saved_run"], abs=0.05)
    out = np.array(PEER_PITCH_OUTPUT)
    np.testing.assert_allclose(np.degrees(np.interp(out[:, 0], run.t, run.psi)), out[:, 1], atol=0.2)


def test_reference_is_converged_and_consistent(run):
    coarse = ke.peer_pitch(steps_per_period=2000)
    assert coarse.psi_max_deg == pytest.approx(run.psi_max_deg, abs=1e-3)
    # the vectorized moments give the RK4's acceleration (central differences of dpsi)
    i = np.arange(100, len(run.t) - 1, 997)
    h = run.t[1] - run.t[0]
    fd = (run.dpsi[i + 1] - run.dpsi[i - 1]) / (2 * h)
    got = ke.pitch_moments(run.t[i], run.psi[i], run.dpsi[i])["ddpsi"]
    np.testing.assert_allclose(got, fd, rtol=0, atol=1e-3 * np.abs(fd).max())


def test_reference_reproduces_fig6a_ends():
    rows = ke.read_table("fig6a_pitch_vs_hinge.csv")[1]
    for row in (rows[0], rows[-1]):
        k_h, peak = float(row["k_h_uN_um_per_rad"]), float(row["psi_peak_deg"])
        ours = ke.peer_pitch(k_h).psi_max_deg
        print(f"\nFig. 6a: k_h = {k_h:.1f} uN um/rad: peer {peak:.4f} deg, reference {ours:.4f} deg")
        assert ours == pytest.approx(peak, abs=1.0)
