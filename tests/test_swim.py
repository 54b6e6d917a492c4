"""Tests of jaxflick.swim: hook torque sense, Eq 7 solve, SO(3) integration, simulate."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _standins import (
    exact_perpendicular_torque,
    helix_rft_resistance,
    spheroid_pole_resistance,
)
from helpers import central_difference

import jaxflick as jf
from jaxflick import geometry, hook, rft, stokes, swim


@pytest.fixture(scope="module")
def mats():
    Rc = spheroid_pole_resistance()
    Rf, tip, hand = helix_rft_resistance()
    return Rc, Rf, tip


@pytest.fixture(scope="module")
def sw(mats):
    Rc, Rf, tip = mats
    return swim.Swimmer(Rc, Rf, tip, hook_model=swim.LinearHook("tangent"))


def _axis(theta, phi):
    return jnp.array([np.cos(theta), np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi)])


# ----------------------------------------------------------------- stand-ins are right
def test_standin_spheroid_matches_references_and_stokes():
    """Closed-form check values of REFERENCES.md (a = 1.6 um, b = 0.6 um, mu = 1 mPa s)."""
    from _standins import spheroid_center_coefficients

    got = np.array(spheroid_center_coefficients(1.6e-6, 0.6e-6, 1e-3))
    want = np.array([1.514e-8, 1.825e-8, 1.103e-20, 2.947e-20])
    np.testing.assert_allclose(got, want, rtol=2e-3)
    # and jaxflick.stokes' closed form about the pole with gap 0 equals the stand-in
    R = stokes.spheroid_resistance(jf.CellBody(), jf.Fluid(), gap=0.0)
    np.testing.assert_allclose(R, spheroid_pole_resistance(), rtol=1e-12, atol=1e-30)


def test_rft_resistance_matches_standin_and_pushes(mats):
    """rft.centreline_resistance with spin drag (trapezoid) vs the stand-in (Gauss)."""
    _, Rf, tip = mats
    R = rft.centreline_resistance(jf.Flagellum(), jf.Fluid(), spin_drag=True)
    d = np.sqrt(np.diag(np.asarray(Rf)))
    # compare in the scale-free form D^-1/2 R D^-1/2 (entries mix N s/m ... N m s)
    np.testing.assert_allclose(R / np.outer(d, d), Rf / np.outer(d, d), rtol=0, atol=5e-5)
    assert float(R[0, 3]) > 0  # spinning about +x pushes the fluid toward +x
    assert np.all(np.linalg.eigvalsh(0.5 * (R + R.T)) > 0)
    np.testing.assert_allclose(R, R.T, rtol=0, atol=1e-12 * float(np.abs(R).max()))


# ----------------------------------------------------------------- hook torque sense
@pytest.mark.validation
@pytest.mark.parametrize("k_h", [0.36, 0.55, 1.0])
@pytest.mark.parametrize("phi", [0.3, 2.0, -2.5])
def test_linear_torque_direction_matches_exact_inverse(k_h, phi):
    """PITFALL: the sense of the -phi_M rotation of Eq 6 follows from our hook solution.

    For a small tilt the tangent linear model must give the exact inverse of the hook map
    (jaxflick.hook.exact_bending_torque and the independent stand-in) to O(theta^2); the
    opposite sense of rotation is off by ~2 beta_phi in angle and must fail.
    """
    r = _axis(1e-3, phi)
    m_exact = np.asarray(hook.exact_bending_torque(k_h, r, -1.0))
    m_stand = np.asarray(exact_perpendicular_torque(k_h, r, -1.0))[1:]
    np.testing.assert_allclose(m_exact, m_stand, rtol=1e-9, atol=1e-14)
    m_lin = np.asarray(
        swim.LinearHook("tangent").perpendicular_torque(
            swim.LinearHook("tangent").prepare(jnp.asarray(k_h)), r, -1.0
        )
    )
    assert abs(m_lin[0]) < 1e-15
    rel = np.linalg.norm(m_lin[1:] - m_exact) / np.linalg.norm(m_exact)
    assert rel < 2e-3, rel
    # the other sense (rotation by +phi_M) disagrees by 2 sin(beta_phi) in relative norm
    wrong = swim.LinearHook("tangent").perpendicular_torque(
        swim.LinearHook("tangent").prepare(jnp.asarray(k_h)), r, +1.0
    )
    rel_wrong = np.linalg.norm(np.asarray(wrong)[1:] - m_exact) / np.linalg.norm(m_exact)
    assert rel_wrong > 0.5 * 2 * np.sin(0.5 / k_h)


@pytest.mark.parametrize("coefficients", ["ours", "paper"])
def test_fitted_linear_hook_direction_small_tilt(coefficients):
    """The fitted coefficients ("ours" = hook.linear_response, "paper" = Eq A1) agree with
    the exact inverse in direction at small tilt (beta_phi = 1/(2 k_h) exactly at m -> 0)."""
    k_h = 0.55
    model = swim.LinearHook(coefficients)
    r = _axis(2e-3, 1.1)
    m_lin = np.asarray(model.perpendicular_torque(model.prepare(jnp.asarray(k_h)), r, -1.0))
    m_ex = np.asarray(hook.exact_bending_torque(k_h, r, -1.0))
    a, b = m_lin[1:], m_ex
    ang = np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b)
    print(
        f"\n[{coefficients}] torque direction error at theta = 0.11 deg: {np.degrees(ang):.3g} deg,"
        f" magnitude ratio {np.linalg.norm(m_lin) / np.linalg.norm(m_ex):.4f}"
    )
    assert abs(ang) < np.radians(2.0)
    assert abs(np.linalg.norm(m_lin) / np.linalg.norm(m_ex) - 1) < 0.08


def test_exact_hook_model_in_swimmer(mats):
    Rc, Rf, tip = mats
    ex = swim.Swimmer(Rc, Rf, tip, hook_model=swim.ExactHook())
    lin = swim.Swimmer(Rc, Rf, tip, hook_model=swim.LinearHook("tangent"))
    q = swim.quaternion_from_axis(_axis(1e-3, 0.7), 0.4)
    v1 = swim.velocities(ex, 0.5, q)
    v2 = swim.velocities(lin, 0.5, q)
    np.testing.assert_allclose(
        v1.hook_torque,
        v2.hook_torque,
        rtol=0,
        atol=3e-3 * float(np.linalg.norm(v2.hook_torque[1:])),
    )
    # large deflection: exact torque puts the hook end exactly at r
    r = _axis(0.8, -1.0)
    m = ex.hook_model.perpendicular_torque(jnp.asarray(0.5), r, -1.0)
    d = hook.exact_end_direction(0.5, m[1:], -1.0)
    np.testing.assert_allclose(d, r, atol=1e-10)


# ----------------------------------------------------------------- rotations
def test_quaternion_helpers():
    rng = np.random.default_rng(0)
    for _ in range(5):
        r = rng.normal(size=3)
        r[0] = abs(r[0])
        r /= np.linalg.norm(r)
        spin = rng.uniform(-3, 3)
        Q = swim.quaternion_to_matrix(swim.quaternion_from_axis(jnp.asarray(r), spin))
        np.testing.assert_allclose(Q @ Q.T, np.eye(3), atol=1e-13)
        np.testing.assert_allclose(np.linalg.det(Q), 1.0, atol=1e-13)
        np.testing.assert_allclose(Q[:, 0], r, atol=1e-13)
    # regular at the axis (gradients finite)
    g = jax.jacfwd(lambda v: swim.quaternion_from_axis(v))(jnp.array([1.0, 0.0, 0.0]))
    assert np.all(np.isfinite(g))
    th, ph = swim.axis_angles(_axis(0.3, -2.0))
    np.testing.assert_allclose([th, ph], [0.3, -2.0], atol=1e-14)


# ----------------------------------------------------------------- Eq 7
def test_eq7_balances_and_equivariance(sw):
    """The 12 x 12 solution satisfies Eq 7 and rotates with the flagellum about the body axis
    (axisymmetric body, rotation-equivariant hook model)."""
    q = swim.quaternion_from_axis(_axis(0.2, 0.5), 0.3)
    v = swim.velocities(sw, 0.7, q)
    Q = swim.quaternion_to_matrix(q)
    QQ = np.kron(np.eye(2), np.asarray(Q))
    Rfb = QQ @ np.asarray(sw.flagellum_resistance) @ QQ.T
    lhs_b = np.asarray(sw.body_resistance) @ np.concatenate([v.V, v.omega_body])
    lhs_f = Rfb @ np.concatenate([v.V, v.omega_flagellum])
    load = np.concatenate([v.hook_force, v.hook_torque])
    np.testing.assert_allclose(lhs_b, load, rtol=1e-9, atol=1e-9 * np.abs(load).max())
    np.testing.assert_allclose(lhs_f, -load, rtol=1e-9, atol=1e-9 * np.abs(load).max())
    np.testing.assert_allclose(v.hook_torque[0], sw.hook_torque_x, rtol=1e-14)
    # equivariance: rotate flagellum by alpha about x -> all vectors rotate by alpha
    a = 0.9
    qa = jnp.array([np.cos(a / 2), np.sin(a / 2), 0, 0])
    v2 = swim.velocities(sw, 0.7, geometry.qmul(qa, q))
    Ra = swim.quaternion_to_matrix(qa)
    for f in ("V", "omega_body", "omega_flagellum", "hook_force", "hook_torque"):
        x1, x2 = np.asarray(Ra @ getattr(v, f)), np.asarray(getattr(v2, f))
        np.testing.assert_allclose(x2, x1, rtol=1e-9, atol=1e-9 * np.abs(x1).max())


def test_aligned_swimming_speed_per_turn(sw):
    """Aligned flagellum: the cell is pushed toward -x; distance per turn printed beside the
    measured 0.113 um per turn (Magariyama et al. 1995) -- RFT stand-in matrices here."""
    v = swim.velocities(sw, 1.0, jnp.array([1.0, 0, 0, 0]))
    rel = float(v.omega_flagellum[0] - v.omega_body[0])
    per_turn = -float(v.V[0]) / (rel / (2 * np.pi))
    print(f"\nRFT/spheroid swimmer: {per_turn * 1e6:.4f} um per turn (measured 0.113)")
    assert v.V[0] < 0 and rel > 0
    assert 0.05e-6 < per_turn < 0.2e-6


def test_velocity_gradient_through_resistance(mats):
    """Gradients flow through the resistance matrices: d V_x / d (scale of R_c) vs FD."""
    Rc, Rf, tip = mats
    q = swim.quaternion_from_axis(_axis(0.1, 0.4), 0.2)

    def f(s):
        m = swim.Swimmer(Rc * s, Rf, tip, hook_model=swim.LinearHook("tangent"))
        return swim.velocities(m, 0.6, q).V[0]

    g = jax.grad(f)(1.0)
    fd = central_difference(f, 1.0)
    np.testing.assert_allclose(g, fd, rtol=1e-6)


def test_swimmer_validation(mats):
    Rc, Rf, tip = mats
    with pytest.raises(ValueError, match="forward run"):
        swim.Swimmer(Rc, Rf, tip, motor=jf.Motor(torque=-2e-18))
    # params.Motor's sign convention: torque > 0 is a forward run, M_M = -torque along x
    sw = swim.Swimmer(Rc, Rf, tip, motor=jf.Motor(torque=3e-18))
    assert float(sw.hook_torque_x) == -3e-18
    with pytest.raises(ValueError, match="body_resistance"):
        swim.Swimmer(Rc[:5], Rf, tip)
    with pytest.raises(ValueError, match="flagellum_resistance"):
        swim.Swimmer(Rc, -Rf, tip)
    with pytest.raises(ValueError, match="coefficients"):
        swim.LinearHook("bogus")
    with pytest.raises(ValueError, match="n_revolutions"):
        swim.simulate(swim.Swimmer(Rc, Rf, tip), 1.0, -1.0)
    with pytest.raises(ValueError, match="body_method"):
        swim.Swimmer.from_params(jf.CellBody(), jf.Flagellum(), jf.Fluid(), body_method="x")


# ----------------------------------------------------------------- simulate
@pytest.mark.validation
def test_simulate_vmap_equals_loop_and_norms(sw):
    ks = jnp.array([1.0, 0.5])
    batch = jax.vmap(lambda k: swim.simulate(sw, k, 3.0).r)(ks)
    for i, k in enumerate(ks):
        one = swim.simulate(sw, k, 3.0)
        np.testing.assert_allclose(batch[i], one.r, atol=1e-10)
    tr = swim.simulate(sw, 1.0, 3.0)
    np.testing.assert_allclose(np.linalg.norm(tr.r, axis=-1), 1.0, atol=1e-12)
    assert tr.t.shape == (3 * 32 + 1,)
    # the spin phase advances by ~2 pi per aligned revolution time
    np.testing.assert_allclose(tr.spin_phase[-1], 3 * 2 * np.pi, rtol=2e-2)
    # swims toward -x in the lab (body starts aligned with the lab x axis)
    assert float(tr.position[-1, 0]) < 0
    np.testing.assert_allclose(np.linalg.norm(tr.tip[0]), np.linalg.norm(sw.tip), rtol=1e-12)
