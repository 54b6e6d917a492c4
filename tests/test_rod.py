"""Tests of jaxflick.rod (elastic rod and its time stepping): base motions, stress-free helix,
Kirchhoff loads, dissipation, rigid-body limit, implicit vs explicit stepping, the step set by
the motion, gradients through the time stepping, bad input.

Beside it: test_rod_stepper (ROS2 order), test_rod_linear_theory (the discrete rod's linear
theory and bending relaxation), test_rod_coupling (centreline quadrature, couplings a and
b), test_rod_local_drag (resistive-force coupling)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxflick  # noqa: F401  (float64)
from jaxflick import geometry as Q
from jaxflick import rod as R
from jaxflick.params import Flagellum

FL = Flagellum()
MU = 1e-3
EPS = 3 * float(FL.filament_radius)
REV = 1e-2  # one flagellar revolution at 100 Hz (s)
OMEGA = 2 * np.pi / REV


@pytest.fixture(scope="module")
def helix10():
    return R.helix_rod(FL, 10)


@pytest.fixture(scope="module")
def coupling():
    return R.CentrelineCoupling(viscosity=MU, eps=EPS)


def test_base_motions_and_sampled_interpolation():
    pr = R.PrecessingRotation(omega=OMEGA, cone_angle=0.4, precession_rate=OMEGA / 7)
    x, q, v, w = pr.state(0.013)
    axis = Q.qrotate(q, jnp.array([1.0, 0, 0]))
    assert abs(float(axis[0]) - np.cos(0.4)) < 1e-12  # axis stays on the cone
    ts = np.linspace(0, 0.03, 301)
    poses = [pr.pose(t) for t in ts]
    bm = R.BaseMotion(ts, np.array([p[0] for p in poses]), np.array([p[1] for p in poses]))
    for t in (0.00123, 0.0171, 0.0299):
        xa, qa, va, wa = pr.state(t)
        xi, qi, vi, wi = bm.state(t)
        np.testing.assert_allclose(Q.qmat(qi), Q.qmat(qa), atol=2e-5)
        np.testing.assert_allclose(wi, wa, rtol=0, atol=2e-2 * np.linalg.norm(wa))
    with pytest.raises(ValueError, match="times"):
        R.BaseMotion([0.0, 0.0], np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)))
    with pytest.raises(ValueError, match="cone_angle"):
        R.PrecessingRotation(omega=1.0, cone_angle=-0.1, precession_rate=1.0)


@pytest.mark.validation
def test_stress_free_helix(helix10):
    rod = helix10
    f, m = rod.resultants(rod.x_ref, rod.q_ref)
    g, n = rod.loads(rod.x_ref, rod.q_ref)
    fscale = float(FL.EA) * 1e-12  # N: strain 1e-12
    mscale = float(FL.EI) / float(rod.ds) * 1e-12
    assert float(jnp.max(jnp.abs(f))) < fscale and float(jnp.max(jnp.abs(m))) < mscale
    assert float(jnp.max(jnp.abs(g))) < fscale and float(jnp.max(jnp.abs(n))) < mscale
    # intrinsic curvature is that of the helix: |Omega_bend| ~ curvature of the helix
    assert float(jnp.max(jnp.linalg.norm(rod.omega0[:, :2], axis=1))) > 1e5
    # a bent configuration is not stress free
    x2 = rod.x_ref.at[-1].add(jnp.array([0.0, 1e-8, 0.0]))
    assert float(jnp.max(jnp.abs(rod.loads(x2, rod.q_ref)[0]))) > 1e3 * fscale


def test_loads_match_kirchhoff_stretch_forces(helix10):
    """g_k = F_{k+1/2} - F_{k-1/2} (REFERENCES.md) for a stretched/sheared rod."""
    rod = helix10
    x = rod.x_ref * 1.001 + 1e-9 * jnp.sin(jnp.arange(11.0))[:, None]
    f, _ = rod.resultants(x, rod.q_ref)
    g, _ = rod.loads(x, rod.q_ref)
    fp = jnp.concatenate([f, jnp.zeros((1, 3))])
    fm = jnp.concatenate([jnp.zeros((1, 3)), f])
    np.testing.assert_allclose(g, fp - fm, rtol=0, atol=1e-9 * float(jnp.max(jnp.abs(g))))


def _prec(omega, cone, rate):
    # one base-motion class for the fast tests (one compilation)
    return R.PrecessingRotation(omega=omega, cone_angle=cone, precession_rate=rate)


@pytest.mark.validation
def test_helix_at_rest_stays_at_rest(helix10, coupling):
    base = _prec(0.0, 0.0, 0.0)
    # two saved times, as the stiff-rod test below: one compiled program serves both
    sol = R.simulate(helix10, coupling, base, jnp.array([0.0, 0.01]))
    assert float(jnp.max(jnp.abs(sol.x - sol.x[0]))) < 1e-15
    assert int(sol.num_steps) < 20


def test_mobility_symmetric_positive(helix10, coupling):
    m = coupling.mobility(helix10.x_ref, helix10.q_ref)
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-10 * float(jnp.max(jnp.abs(m))))
    assert float(jnp.min(jnp.linalg.eigvalsh(m))) > 0


@pytest.mark.slow
def test_free_rod_energy_never_increases(helix10, coupling):
    rod = helix10
    key = jax.random.PRNGKey(1)
    x0 = rod.x_ref + 2e-8 * jax.random.normal(key, rod.x_ref.shape)
    s0 = R.RodState(x0, rod.q_ref)
    ts = jnp.linspace(0.0, 2e-3, 41)
    sol = R.simulate(rod, coupling, None, ts, state0=s0, rtol=1e-6, atol=1e-8)
    e = np.asarray(jax.vmap(rod.energy)(sol.x, sol.q))
    assert e[-1] < 1e-3 * e[0]
    assert np.all(np.diff(e) <= 1e-9 * e[0]), np.diff(e).max()


def test_stiff_rod_rotates_rigidly_with_rigid_resistance(helix10, coupling):
    import equinox as eqx

    rod = eqx.tree_at(
        lambda r: (r.EI, r.GJ, r.EA, r.GA),
        helix10,
        (helix10.EI * 1e3, helix10.GJ * 1e3, helix10.EA * 1e3, helix10.GA * 1e3),
    )
    base = _prec(OMEGA, 0.0, 0.0)
    t1 = 0.25 * REV
    sol = R.simulate(rod, coupling, base, jnp.array([0.0, t1]), rtol=1e-6, atol=1e-6)
    rig = R.rigid_state(rod, base, t1)
    dev = float(jnp.max(jnp.linalg.norm(sol.x[-1] - rig.x, axis=1)))
    print(f"\nstiff rod (x1000): max deviation from rigid {dev:.2e} m")
    assert dev < 1e-3 * float(FL.helix_radius), dev
    u, w, g, m = R.velocities(rod, coupling, base, t1, sol.x[-1], sol.q[-1])
    F, T = R.total_load(sol.x[-1], g, m, jnp.zeros(3))
    res = R.rigid_resistance(coupling, rig.x, rig.q, jnp.zeros(3))
    FT = res @ jnp.array([0, 0, 0, OMEGA, 0, 0])
    print(f"total force {np.asarray(F)} vs rigid {np.asarray(FT[:3])} N")
    print(f"total torque {np.asarray(T)} vs rigid {np.asarray(FT[3:])} N m")
    np.testing.assert_allclose(F, FT[:3], rtol=0, atol=5e-3 * float(jnp.linalg.norm(FT[:3])))
    np.testing.assert_allclose(T, FT[3:], rtol=0, atol=5e-3 * float(jnp.linalg.norm(FT[3:])))
    np.testing.assert_allclose(
        w, jnp.broadcast_to(jnp.array([OMEGA, 0, 0]), w.shape), atol=2e-3 * OMEGA
    )
    # left-handed helix turning about +x: force on the fluid along +x (thrust on the
    # flagellum along -x: it pushes the cell toward -x)
    print(f"\nrigid helix, omega={OMEGA:.1f}/s: force on fluid {np.asarray(FT[:3])} N")
    assert float(FT[0]) > 0


@pytest.mark.validation
def test_implicit_matches_explicit_euler(helix10, coupling):
    """ROS2 and ROS34PW2 vs forward Euler, dt = 4e-9 s (stability limit 2/|lambda_max| ~
    6.4e-9 s for N = 10), over 1e-4 s (1/100 revolution)."""
    base = _prec(OMEGA, 0.3, OMEGA / 5)
    t1 = 1e-4
    eul = R.simulate_euler(helix10, coupling, base, 0.0, 4e-9, 25_000)
    imp = R.simulate(helix10, coupling, base, jnp.array([0.0, t1]), rtol=1e-6, atol=1e-7)
    rig = R.rigid_state(helix10, base, t1).x
    defl = float(jnp.max(jnp.linalg.norm(eul.x[-1] - rig, axis=1)))
    diff = float(jnp.max(jnp.linalg.norm(imp.x[-1] - eul.x[-1], axis=1)))
    print(
        f"\nmax deformation {defl:.3e} m, |implicit - Euler| {diff:.3e} m, "
        f"implicit steps {int(imp.num_steps)} vs 25000 Euler steps"
    )
    assert defl > 1e-10
    assert diff < 1e-2 * defl
    w3 = R.simulate(helix10, coupling, base, jnp.array([0.0, t1]), rtol=1e-6, atol=1e-7,
                    solver="ros34pw2")  # fmt: skip
    diff3 = float(jnp.max(jnp.linalg.norm(w3.x[-1] - eul.x[-1], axis=1)))
    print(f"|ROS34PW2 - Euler| {diff3:.3e} m in {int(w3.num_steps)} steps")
    assert diff3 < 1e-2 * defl


def test_step_is_set_by_the_motion(helix10, coupling):
    base = _prec(OMEGA, 0.3, OMEGA / 5)
    sol = R.simulate(helix10, coupling, base, jnp.array([0.0, REV]))
    print(f"\none revolution: {int(sol.num_steps)} accepted, {int(sol.num_rejected)} rejected")
    assert int(sol.num_steps) <= 100  # mean step >= 1/100 revolution
    stretch, seg = R.arclength_change(sol)
    assert float(jnp.max(jnp.abs(seg))) < 2e-3


def test_bad_input():
    with pytest.raises(ValueError, match="eps"):
        R.CentrelineCoupling(viscosity=MU, eps=-1.0)
    with pytest.raises(ValueError, match="n_segments"):
        R.helix_rod(FL, 1)
    with pytest.raises(ValueError, match="solver"):
        R.simulate(
            R.helix_rod(FL, 4),
            R.CentrelineCoupling(viscosity=MU, eps=EPS),
            None,
            [0.0, 1.0],
            solver="rk4",
        )


@pytest.mark.validation
def test_gradient_of_endpoint_displacement_wrt_EI():
    rod = R.helix_rod(FL, 6)
    cp = R.CentrelineCoupling(viscosity=MU, eps=EPS)
    omega = 2 * np.pi * 100
    base = R.PrecessingRotation(omega=omega, cone_angle=0.3, precession_rate=omega / 5)
    ts = jnp.array([0.0, 1e-3])

    def disp(ei, loop="scan"):
        r = eqx.tree_at(lambda r: (r.EI, r.GJ), rod, (ei, ei))
        # about 310 steps are taken; reverse mode runs the scan over all max_steps
        sol = R.simulate(r, cp, base, ts, rtol=1e-6, atol=1e-6, loop=loop, max_steps=400)
        return R.endpoint_displacement(r, base, sol)[-1]

    ei = float(FL.EI)
    g = float(jax.grad(disp)(jnp.asarray(ei)))
    h = 1e-3 * ei
    fd = (float(disp(ei + h, "while")) - float(disp(ei - h, "while"))) / (2 * h)
    print(f"\nd|r-r0|/dEI: autodiff {g:.6e}, central FD {fd:.6e} m/(N m^2)")
    assert g < 0  # stiffer flagellum bends less
    assert abs(g - fd) < 2e-3 * abs(fd)
