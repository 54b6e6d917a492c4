"""The hook's linear response (paper Appendix A, Eq A1) and the force effect of Fig 7."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxflick import hook
from jaxflick.params import Hook


def test_linear_fit_errors_and_coefficients_vs_paper():
    """The linear fits are within 5% where theta < 55 deg and phi < 100 deg (Appendix A).

    Checked against our own ODE angles over 0 < 1/k_h <= 3, m in [0, 0.5] (21 points).
    We find (anchored fit) max errors 4.68% (theta) and 2.74% (phi); asserted < 5% and to
    +-0.1 percentage points of these values. Differences to Eq A1 are printed.
    """
    u = np.linspace(0.05, 3.0, 60)
    d = hook.linear_fit_data(1 / u, n_fit=21)
    th, ph = np.asarray(d["theta"]), np.asarray(d["phi"])
    inside = (np.degrees(th) < 55) & (np.degrees(ph) < 100)
    e_t = np.abs(np.asarray(d["theta_fit"]) - th)[:, 1:] / th[:, 1:]
    e_p = np.abs(np.asarray(d["phi_fit"]) - ph) / np.abs(ph)
    et, ep = e_t[inside[:, 1:]].max(), e_p[inside].max()
    print(f"max theta {np.degrees(th).max():.1f} deg, max phi {np.degrees(ph).max():.1f} deg")
    print(
        f"linear-fit max error inside theta<55, phi<100: theta {100 * et:.2f}%, "
        f"phi {100 * ep:.2f}% (paper: < 5%)"
    )
    assert et < 0.05 and ep < 0.05
    assert abs(100 * et - 4.68) < 0.1 and abs(100 * ep - 2.74) < 0.1
    ours = d["coefficients"]
    paper = hook.paper_coefficients(1 / u)
    for name, a, b in zip(("alpha_theta", "alpha_phi", "beta_phi"), ours, paper):
        diff = np.abs(np.asarray(a) - np.asarray(b))
        print(
            f"{name}: max |ours - Eq A1| = {diff.max():.4f} at 1/k_h = {u[diff.argmax()]:.2f}"
            f" (ours {float(np.asarray(a)[diff.argmax()]):.4f}, "
            f"Eq A1 {float(np.asarray(b)[diff.argmax()]):.4f})"
        )
    # Our own values (anchored least squares), with tolerances from the RK4 error (<1e-8):
    assert np.max(np.abs(np.asarray(ours[2]) - 0.5 * u)) < 1e-8  # beta_phi = 1/(2 k_h)
    assert np.max(np.abs(np.asarray(ours[0]) - np.asarray(paper[0]))) < 0.065
    assert np.max(np.abs(np.asarray(ours[1]) - np.asarray(paper[1]))) < 0.075


def test_motor_torque_invariance_through_wrapper():
    """M_M in {500, 1000, 2000, 4000, 6000} pN nm at equal k_H give equal angles (1e-12)."""
    L = 100e-9
    for k_h in (0.4, 1.0):
        res = []
        for mm in (500, 1000, 2000, 4000, 6000):
            M_M = mm * 1e-21
            EI = k_h * M_M * L
            d = hook.deflection(Hook(length=L, EI=EI, GJ=EI), M_M, 0.3 * M_M)
            res.append((float(d.theta), float(d.phi)))
        res = np.array(res)
        print(f"k_H = {k_h}: theta, phi over motor torques:", res.tolist())
        assert np.max(np.abs(res - res[0])) < 1e-12
        th, ph = hook.end_angles(k_h, 0.3)
        assert abs(res[0, 0] - float(th)) < 1e-12 and abs(res[0, 1] - float(ph)) < 1e-12


def test_wrapper_vector_torque_is_rotation_about_x():
    """A perpendicular torque at angle chi gives phi shifted by chi - 90 deg (F = 0): 1e-10."""
    hk = Hook()
    M_M = 2000e-21
    d_z = hook.deflection(hk, M_M, 0.4 * M_M)
    chi = 0.7
    d_v = hook.deflection(hk, M_M, 0.4 * M_M * jnp.array([np.cos(chi), np.sin(chi)]))
    assert abs(float(d_v.theta - d_z.theta)) < 1e-10
    assert abs(float(d_v.phi - d_z.phi) - (chi - np.pi / 2)) < 1e-10


def test_fig7_force_effect():
    """Fig 7: F_0 = (1, 0, 0.8) pN, M_M = 2000 pN nm, M_app/M_M = 0.5, k_H in [0.2, 2].

    Paper: force effect < 4%, end displacement up to ~0.5 L_H. Ours, on the grid
    k_H = linspace(0.2, 2, 37) + {1/3} (below k_H ~ 0.16 phi_M > 180 deg wraps), asserted
    to +-0.02 percentage points / +-0.003 L_H:
    - shift of the end tangent against the moment's deflection, |d3_MF - d3_M| / |d3_M - x|:
      3.999% max for k_H >= 0.4 (tends to 4% = F_z L_H / (2 M_app) at large k_H), 4.07% at
      k_H = 1/3, 6.92% max overall (k_H = 0.2): the paper's "< 4%" holds in this measure
      for k_H >= 0.4;
    - |d theta| / theta_M: 1.20% max for k_H >= 1/3, 5.53% max overall (k_H = 0.2, where
      theta_M is small);
    - |d phi| / phi_M grows to 16.0% at k_H = 2: phi_M ~ 1/(2 k_H) is small there while the
      force's moment turns the bending plane by ~F_z L_H / (2 M_app) rad;
    - end displacement |x(L_H) - L_H x| / L_H: max 0.565 (k_H = 0.25).
    """
    k = np.concatenate([np.linspace(0.2, 2.0, 37), [1 / 3]])
    r = {key: np.asarray(v) for key, v in hook.force_effect(k)._asdict().items()}
    third, big = k >= 1 / 3 - 1e-12, k >= 0.4 - 1e-12
    stats = dict(
        direction_k_ge_04=np.abs(r["pct_direction"][big]).max(),
        direction_k_ge_third=np.abs(r["pct_direction"][third]).max(),
        direction_all=np.abs(r["pct_direction"]).max(),
        theta_k_ge_third=np.abs(r["pct_theta"][third]).max(),
        theta_all=np.abs(r["pct_theta"]).max(),
        phi_all=np.abs(r["pct_phi"]).max(),
        displacement_over_L_H=r["disp_MF"].max(),
    )
    for key, v in stats.items():
        print(f"Fig 7 {key}: ours {v:.3f} (paper: force effect < 4%, displacement ~0.5 L_H)")
    assert stats["direction_k_ge_04"] == pytest.approx(3.999, abs=0.02)
    assert stats["direction_k_ge_third"] == pytest.approx(4.07, abs=0.02)
    assert stats["direction_all"] == pytest.approx(6.92, abs=0.02)
    assert stats["theta_k_ge_third"] == pytest.approx(1.20, abs=0.02)
    assert stats["theta_all"] == pytest.approx(5.53, abs=0.02)
    assert stats["phi_all"] == pytest.approx(16.01, abs=0.02)
    assert stats["displacement_over_L_H"] == pytest.approx(0.565, abs=0.003)
    # Sign of F_0: F = F_0 is the force the hook applies on the cell body, so F_x > 0 is
    # tension of the hook. The compressive variant F_0 = (-1, 0, 0.8) pN (a pushing
    # flagellum) is printed and asserted too: end-tangent shift 5.75% (k_H >= 0.4), 16.0%
    # overall; |d theta|/theta 4.14% for k_H >= 1/3; displacement 0.551 L_H.
    compressive = hook.force_effect(k, force=(-1e-12, 0, 0.8e-12))
    rc = {key: np.asarray(v) for key, v in compressive._asdict().items()}
    comp = dict(
        direction_k_ge_04=np.abs(rc["pct_direction"][big]).max(),
        direction_all=np.abs(rc["pct_direction"]).max(),
        theta_k_ge_third=np.abs(rc["pct_theta"][third]).max(),
        displacement_over_L_H=rc["disp_MF"].max(),
    )
    for key, v in comp.items():
        print(f"Fig 7, compressive F_0 = (-1, 0, 0.8) pN, {key}: ours {v:.3f}")
    assert comp["direction_k_ge_04"] == pytest.approx(5.75, abs=0.02)
    assert comp["direction_all"] == pytest.approx(16.04, abs=0.05)
    assert comp["theta_k_ge_third"] == pytest.approx(4.14, abs=0.02)
    assert comp["displacement_over_L_H"] == pytest.approx(0.551, abs=0.003)
