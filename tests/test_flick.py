"""Tests of jaxflick.flick, the coupled body + flexible hook + flexible flagellum swimmer: the
model and its instantaneous solve.

Fast: per-segment rods, stiffness schedules, the independent rigid-swimmer route against the
Schur-complement route, the motor law, steric contact, input errors. Validation: hydrodynamics
against the converged surface Stokeslet references of jaxflick.stokes (flagellum resistance,
free rigid swimmer), force and torque balance, the joint solve under a torque-speed law.
Time integration: test_flick_dynamics; Floquet analysis: test_flick_floquet.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import jaxflick  # noqa: F401  (float64)
from jaxflick import flick as F
from jaxflick import geometry, stokes
from jaxflick import rod as R
from jaxflick.params import CellBody, Flagellum, Fluid, Hook, Motor
from jaxflick.stokes import rigid_node_modes

FL, FLUID, HOOK = Flagellum(), Fluid(), Hook()
T_MOTOR = 2000e-21


@pytest.fixture(scope="module")
def model():
    return F.flick_swimmer(n_hook=10, n_flagellum=30, n_body=200, motor=Motor(T_MOTOR))


@pytest.mark.validation
def test_per_segment_rod_equals_uniform_rod():
    """A Rod given per-segment arrays equal to the scalars has the same energy and loads."""
    r1 = R.helix_rod(FL, 8)
    n = r1.n_segments
    r2 = R.rod_from_shape(
        r1.x_ref,
        np.tile([1.0, 0, 0], (n + 1, 1)),
        frames=r1.q_ref,
        EI=np.full(n, float(FL.EI)),
        GJ=np.full(n, float(FL.GJ)),
        EA=np.full(n, float(FL.EA)),
        GA=np.full(n, float(FL.GA)),
        radius=float(FL.filament_radius),
        ds=np.full(n, float(r1.ds)),
    )
    rng = np.random.default_rng(0)
    x = r1.x_ref + 1e-8 * rng.standard_normal(r1.x_ref.shape)
    q = r1.q_ref + 1e-2 * rng.standard_normal(r1.q_ref.shape)
    assert np.isclose(float(r1.energy(x, q)), float(r2.energy(x, q)), rtol=1e-12)
    for a, b in zip(r1.loads(x, q), r2.loads(x, q)):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-30)


@pytest.mark.validation
def test_swimmer_rod_is_stress_free_with_hook_then_flagellum():
    rod = F.swimmer_rod(HOOK, FL, 10, 20)
    assert rod.n_segments == 30
    np.testing.assert_allclose(rod.ds[:10], 1e-8)
    np.testing.assert_allclose(np.sum(rod.ds[10:]), float(FL.length))
    assert float(rod.EI[0]) == float(HOOK.EI) and float(rod.EI[-1]) == float(FL.EI)
    g, m = rod.loads(rod.x_ref, rod.q_ref)
    assert float(jnp.max(jnp.abs(g))) < 1e-25 and float(jnp.max(jnp.abs(m))) < 1e-32


def test_hook_stiffness_schedules():
    w = F.WindingStiffness(unwound=3.6e-26, wound=2.2e-25, t_wind=1e-3, tau=2e-3)
    assert float(w.EI(0.0)) == pytest.approx(3.6e-26)
    assert float(w.EI(1e-3)) == pytest.approx(3.6e-26)
    expect = 2.2e-25 + (3.6e-26 - 2.2e-25) * np.exp(-1.0)
    assert float(w.EI(3e-3)) == pytest.approx(expect, rel=1e-12)
    assert float(w.EI(1.0)) == pytest.approx(2.2e-25, rel=1e-9)
    m = F.flick_swimmer(n_hook=10, n_flagellum=4, n_body=60, hook_stiffness=w)
    r = m.rod_at(jnp.asarray(3e-3))
    assert float(r.EI[0]) == pytest.approx(expect, rel=1e-12)
    assert float(r.EI[-1]) == float(FL.EI)
    assert float(m.k_h(0.0)) == pytest.approx(3.6e-26 / (T_MOTOR * 1e-7), rel=1e-9)


def _flagellum_resistance(n_flag, eps_factor, n_sub):
    rod = F.swimmer_rod(HOOK, FL, 1, n_flag)
    x = rod.x_ref[1:] - rod.x_ref[1]
    eps = jnp.full(x.shape[0], eps_factor * float(FL.filament_radius))
    cp = R.CentrelineCoupling(FLUID.viscosity, eps, ds=rod.ds[1:], n_sub=n_sub)
    mob = cp.mobility(x, None)

    k = rigid_node_modes(x, jnp.zeros(3))
    return np.asarray(k.T @ jnp.linalg.solve(mob, k))


@pytest.mark.validation
def test_centreline_flagellum_matches_surface_stokeslets():
    """Rigid flagellum resistance of the spread centreline blobs (eps = 1.65 a, the
    slender-body match) vs the surface-Stokeslet tube of jaxflick.stokes at its default
    resolution: within 5% on the diagonal and 5% on the thrust coupling R[0, 3] (measured
    within 2.3% and +0.3%). Without spreading (one point per node, ds >> eps) the thrust
    coupling is only ~60%: nodes act as isolated spheres."""
    ref = np.asarray(stokes.flagellum_resistance(FL, FLUID))
    r = _flagellum_resistance(30, 1.65, 6)
    ratio = np.diag(r) / np.diag(ref)
    print("diag ratio", np.round(ratio, 3), "thrust ratio", r[0, 3] / ref[0, 3])
    np.testing.assert_allclose(ratio, 1.0, atol=0.05)
    assert r[0, 3] / ref[0, 3] == pytest.approx(1.0, abs=0.05)
    bare = _flagellum_resistance(30, 1.65, 1)
    assert bare[0, 3] / ref[0, 3] < 0.8
    # converged in the number of spreading points
    fine = _flagellum_resistance(30, 1.65, 10)
    np.testing.assert_allclose(np.diag(fine), np.diag(r), rtol=0.01)
    assert fine[0, 3] == pytest.approx(r[0, 3], rel=0.01)


@pytest.mark.validation
def test_rigid_swimmer_matches_the_hydrodynamics(model):
    """Rigid hook + flagellum: our coupled mobility vs `stokes.free_swimmer` (surface
    Stokeslets on body and flagellum) at the same motor torque: speed within 3%, motor rate
    within 6% (measured: -1.1% and -1.6%; the centreline flagellum is 1.5% more resistant
    in axial rotation, test above), body counter-rotation within 3%."""
    fs = stokes.free_swimmer(CellBody(), FL, FLUID, 1.0)
    omega = T_MOTOR / float(fs.M_x)
    ours = F.rigid_swimmer(model)
    speed_ref = omega * float(fs.speed)
    print(
        f"speed {1e6 * float(ours.speed):.2f} vs {1e6 * speed_ref:.2f} um/s; motor rate "
        f"{float(ours.psi_dot):.0f} vs {omega:.0f} rad/s"
    )
    assert float(ours.speed) == pytest.approx(speed_ref, rel=0.03)
    assert float(ours.psi_dot) == pytest.approx(omega, rel=0.06)
    wx_ref = omega * float(fs.angular_velocity[0])
    assert float(ours.xi[3]) == pytest.approx(wx_ref, rel=0.03)


@pytest.mark.validation
def test_schur_route_equals_whole_mobility_route(model):
    """The dynamics' Schur-complement solve with a rigid rod (loads from the whole rigid
    system) reproduces the whole-mobility rigid swimmer: feed the rigid solution's rod loads
    through `hydro_matrices` and recover its body velocity and rod velocities."""
    x = model.rod.x_ref
    rig = F.rigid_swimmer(model)
    mats = F.hydro_matrices(model, x)
    a = F.full_mobility(model, x)
    nb = model.body_points.shape[0]
    # rigid velocities of all points, loads from the whole mobility
    xi, wd = rig.xi, rig.psi_dot
    ub = xi[:3] + jnp.cross(xi[3:], model.body_points)
    ex = jnp.array([1.0, 0, 0])
    ur = xi[:3] + jnp.cross(xi[3:] + wd * ex, x)
    wr = jnp.broadcast_to(xi[3:] + wd * ex, x.shape)
    vel = jnp.concatenate([ub.reshape(-1), jnp.concatenate([ur, wr], 1).reshape(-1)])
    sc = np.ones(a.shape[0])
    sc[3 * nb :].reshape(-1, 6)[:, 3:] = float(jnp.min(model.node_eps))  # torque scaling
    loads = sc * jnp.linalg.solve(sc[:, None] * a * sc[None, :], sc * vel)
    rod_loads = loads[3 * nb :]
    v_schur = mats.g @ xi + mats.m_eff @ rod_loads
    np.testing.assert_allclose(v_schur, vel[3 * nb :], rtol=1e-6, atol=1e-9 * float(wd))
    # force- and torque-free: R_b xi + (P^T - G^T) L = 0
    resid = mats.r_body @ xi + (mats.p_t - mats.g.T) @ rod_loads
    thrust = float(jnp.linalg.norm(jnp.sum(rod_loads.reshape(-1, 6)[:, :3], 0)))
    print("force residual / thrust", float(jnp.linalg.norm(resid[:3])) / thrust)
    assert float(jnp.linalg.norm(resid[:3])) < 1e-6 * thrust
    # the rod's torque about the axis equals the motor torque
    assert float((mats.p_t @ rod_loads)[3]) == pytest.approx(T_MOTOR, rel=1e-8)


@pytest.mark.validation
def test_force_and_torque_balance_and_motor_torque(model):
    """At a deformed (tilted, pre-twisted) state: total force and torque on the fluid vanish
    (recomputed from the body point forces), and the joint delivers the motor torque."""
    v = F.initial_state(model, 0.2, azimuth=0.7)
    res = F.balance_residual(model, 0.0, v)
    print("balance residual (force, torque)", res)
    assert res[0] < 1e-8 and res[1] < 1e-8
    st = F.instantaneous(model, 0.0, v)
    joint = st.loads[0, 3:] - st.elastic[0, 3:]
    assert float(joint[0]) == pytest.approx(T_MOTOR, rel=1e-9)


@pytest.mark.validation
def test_pretwist_transmits_motor_torque(model):
    """With the hook's static pre-twist the elastic torque at the base balances the motor
    torque to the discretization's accuracy (2 sin(phi/2) twist strain: ~5%)."""
    st = F.instantaneous(model, 0.0, F.initial_state(model, 0.0))
    assert float(-st.elastic[0, 3]) == pytest.approx(T_MOTOR, rel=0.08)


def test_bad_input():
    with pytest.raises(ValueError, match="motor.torque"):
        F.flick_swimmer(motor=Motor(1e-22))
    with pytest.raises(ValueError, match="n_body"):
        F.flick_swimmer(n_body=10)
    with pytest.raises(ValueError, match="n_hook"):
        F.swimmer_rod(HOOK, FL, 0, 10)
    with pytest.raises(ValueError, match="tau"):
        F.WindingStiffness(unwound=1e-26, wound=2e-25, t_wind=0.0, tau=0.0)
    with pytest.raises(ValueError, match="k_h"):
        F.run_flick(-1.0)
    with pytest.raises(ValueError, match="resolution"):
        F.run_flick(0.5, resolution="huge")
    for bad in (0.0, 0.5):
        with pytest.raises(ValueError, match="rtol"):
            F.run_flick(0.5, rtol=bad)
    with pytest.raises(ValueError, match="stepper"):
        F.run_flick(0.5, stepper="baseline")
    small = F.flick_swimmer(n_hook=2, n_flagellum=4, n_body=60)
    with pytest.raises(ValueError, match="stepper"):
        F.simulate(small, [0.0, 1e-6], stepper="rk4")
    with pytest.raises(ValueError, match="jacobian"):
        F.simulate(small, [0.0, 1e-6], jacobian="sparse")


def test_flick_command_rejects_bad_arguments(capsys):
    from jaxflick import cli

    assert cli.main(["flick", "--k-h", "-1", "--no-cache"]) == 2
    assert "k_h" in capsys.readouterr().err
    assert cli.main(["flick", "--k-h", "0.5", "--frames", "2"]) == 2
    assert "--frames" in capsys.readouterr().err
    assert cli.main(["flick", "--k-h", "0.5", "--movie", "x.png"]) == 2
    assert "--movie" in capsys.readouterr().err
    assert cli.main(["flick"]) == 2
    assert "--k-h is required" in capsys.readouterr().err
    assert cli.main(["flick", "--k-h", "0.5", "--onset", "0.3", "0.5"]) == 2
    assert "need --floquet" in capsys.readouterr().err
    assert cli.main(["flick", "--floquet"]) == 2
    assert "exactly one of --k-h" in capsys.readouterr().err
    assert cli.main(["flick", "--floquet", "--k-h", "0.5", "--steps-per-revolution", "20"]) == 2
    assert "--steps-per-revolution = 20" in capsys.readouterr().err


def _law(knee, zero, torque=T_MOTOR):
    """`Motor` with its torque-speed law given in rad/s (the motor's own unit is Hz)."""
    return Motor(torque, knee_hz=knee / (2 * np.pi), zero_hz=zero / (2 * np.pi))


def test_motor_torque_speed_law():
    """Constant up to the knee, linear to zero at the zero-torque speed (driven sense);
    the law in Hz (`params.Motor`), the rate in rad/s."""
    motor = Motor(T_MOTOR, knee_hz=1e4 / (2 * np.pi), zero_hz=2e4 / (2 * np.pi))
    m = F.flick_swimmer(n_hook=2, n_flagellum=4, n_body=60, motor=motor)
    t = [float(m.motor_torque_at(w)) / T_MOTOR for w in (-5e3, 5e3, 1e4, 1.5e4, 2e4, 2.5e4)]
    np.testing.assert_allclose(t, [1, 1, 1, 0.5, 0, -0.5], atol=1e-12)
    const = F.flick_swimmer(n_hook=2, n_flagellum=4, n_body=60)
    assert float(const.motor_torque_at(1e9)) == T_MOTOR
    with pytest.raises(ValueError, match="knee_hz"):
        Motor(T_MOTOR, knee_hz=1e4)
    with pytest.raises(ValueError, match="knee_hz"):
        Motor(T_MOTOR, knee_hz=3e4, zero_hz=2e4)
    with pytest.raises(ValueError, match="motor"):
        F.flick_swimmer(motor=T_MOTOR)


@pytest.mark.validation
def test_joint_solve_follows_the_torque_speed_law(model):
    """The joint solve is affine in the motor torque at a fixed state, psi_dot = a + b T.
    With a law whose knee lies below the constant-torque rate, the solve must return the
    intersection of that line with T(psi_dot) (closed form), and the joint must deliver
    T(psi_dot); a knee above it leaves the constant-torque solve unchanged."""
    v = F.initial_state(model, 0.2, azimuth=0.4)

    def rate(m):
        st = F.instantaneous(m, 0.0, v)
        return float(st.psi_dot), st

    def with_torque(t, **kw):
        return eqx.tree_at(
            lambda mm: mm.motor.torque,
            F.flick_swimmer(n_hook=10, n_flagellum=30, n_body=200, motor=Motor(T_MOTOR), **kw),
            jnp.asarray(t),
        )

    w1, _ = rate(model)
    w2, _ = rate(with_torque(0.5 * T_MOTOR))
    b = (w1 - w2) / (0.5 * T_MOTOR)
    a = w1 - b * T_MOTOR
    knee, zero = 0.5 * w1, 1.5 * w1
    law = F.flick_swimmer(
        n_hook=10,
        n_flagellum=30,
        n_body=200,
        motor=_law(knee, zero),
    )
    # psi = a + b T0 (zero - psi) / (zero - knee)
    c = b * T_MOTOR / (zero - knee)
    expect = (a + c * zero) / (1 + c)
    w, st = rate(law)
    print(f"constant-torque rate {w1:.1f}, with the law {w:.1f} (closed form {expect:.1f})")
    assert w == pytest.approx(expect, rel=1e-8)
    joint = st.loads[0, 3] - st.elastic[0, 3]
    assert float(joint) == pytest.approx(float(law.motor_torque_at(w)), rel=1e-8)
    assert np.all(F.balance_residual(law, 0.0, v) < 1e-8)
    high = F.flick_swimmer(
        n_hook=10,
        n_flagellum=30,
        n_body=200,
        motor=_law(2 * w1, 3 * w1),
    )
    assert rate(high)[0] == pytest.approx(w1, rel=1e-12)


@pytest.mark.validation
def test_motor_resists_past_its_zero_torque_speed(model):
    """The law holds on both sides of the zero-torque speed. A hook twisted ahead of the
    motor (the pre-twist of -3 x the motor torque) drives the joint forward even without
    motor torque (at a ~ 8e7 rad/s: the hook's base has almost no rotational drag); with a
    law whose zero-torque speed lies below a the solve must return the closed-form
    intersection of psi_dot = a + b T with the law's falling branch, beyond the zero-torque
    speed, where the joint delivers the law's negative (resisting) torque."""
    v = F.initial_state(
        eqx.tree_at(lambda mm: mm.motor.torque, model, jnp.asarray(-3 * T_MOTOR)), 0.2, 0.4
    )

    def rate(m):
        return float(F.instantaneous(m, 0.0, v).psi_dot)

    a = rate(eqx.tree_at(lambda mm: mm.motor.torque, model, jnp.asarray(0.0)))
    b = (rate(model) - a) / T_MOTOR
    knee, zero = 0.1 * a, 0.18 * a
    assert a > 0 and b > 0
    law = F.flick_swimmer(
        n_hook=10,
        n_flagellum=30,
        n_body=200,
        motor=_law(knee, zero),
    )
    c = b * T_MOTOR / (zero - knee)
    expect = (a + c * zero) / (1 + c)
    st = F.instantaneous(law, 0.0, v)
    w = float(st.psi_dot)
    torque = float(st.loads[0, 3] - st.elastic[0, 3])
    print(f"a = {a:.0f} rad/s, zero-torque speed {zero:.0f}, rate {w:.0f}, torque {torque:.3e}")
    assert w == pytest.approx(expect, rel=1e-8)
    assert w > zero
    assert torque < 0 and torque == pytest.approx(float(law.motor_torque_at(w)), rel=1e-8)
    assert np.all(F.balance_residual(law, 0.0, v) < 1e-8)


@pytest.mark.validation
def test_hook_contact_detects_a_loop(model):
    """Straight and quarter-circle hooks are valid; a hook bent into a closed loop touches
    itself (clearance 0) and its curvature radius L_H / (2 pi) = 1.6 hook radii."""
    from jaxflick.flick._analysis import rod_contact

    curv, clear, wall = F.hook_contact(model, F.initial_state(model, 0.0))
    assert curv > 1e3 and clear > 1.0 and wall > 1.0
    curv, clear, wall = F.hook_contact(model, F.initial_state(model, np.pi / 2))
    # quarter circle: radius (2 / pi) L_H = 6.37 hook radii
    assert curv == pytest.approx(2 / np.pi * 10, rel=0.01) and clear > 1.0 and wall > 1.0
    nh = model.n_hook
    rod = model.rod
    s = np.linspace(0, float(HOOK.length), nh + 1)
    rc = float(HOOK.length) / (2 * np.pi)
    hx = np.stack([rc * np.sin(s / rc), rc * (1 - np.cos(s / rc)), 0 * s], 1)
    x = np.concatenate([hx, np.asarray(rod.x_ref[nh + 1 :]) - np.asarray(rod.x_ref[nh]) + hx[-1]])
    ang = s / rc
    qh = np.stack([np.cos(ang / 2), 0 * ang, 0 * ang, np.sin(ang / 2)], 1)  # about z
    q = jnp.concatenate(
        [jnp.asarray(geometry.qmul(jnp.asarray(qh), rod.q_ref[: nh + 1])), rod.q_ref[nh + 1 :]]
    )
    curv, clear, wall = rod_contact(model, jnp.asarray(x), q)
    print("loop: curvature radius / r", curv, "clearance", clear, "wall", wall)
    # the discrete curvature is 2 sin(theta / 2) / ds: 1.7% below 1 / rc at 36 deg per segment
    assert curv == pytest.approx(rc / float(HOOK.radius), rel=0.03)
    assert clear < 0.05


def test_contact_ramp_rounds_only_the_onset(model):
    """`contact_ramp` r(z, w): exactly max(0, z) for |z| >= w, 2 w (u^3 - u^4 / 2) with u = (z
    + w) / (2 w) between (r(0) = 3 w / 16, r(-w / 2) = 2 w (1/64 - 1/512)); r^2 has a
    continuous second derivative at z = +-w (0 and 2 on both sides; the kinked max(0, z)^2
    jumps from 0 to 2 at 0); w = 0 is max(0, z) with finite gradients. The swimmer's energy
    with its default w equals the kinked one's where every overlap is beyond w (the tip
    laid 20 nm beside the hook's middle) and is zero while every gap exceeds w; a bad
    `contact_width` is refused by name."""
    import jax

    from jaxflick.flick._model import contact_energy

    w = 2e-10
    z = jnp.array([-3 * w, -w, -0.5 * w, 0.0, 0.5 * w, w, 4 * w])
    r = np.asarray(F.contact_ramp(z, w))
    u = lambda zz: (zz + w) / (2 * w)  # noqa: E731
    inner = [2 * w * (u(zz) ** 3 - u(zz) ** 4 / 2) for zz in (-0.5 * w, 0.0, 0.5 * w)]
    np.testing.assert_allclose(r, [0, 0, *inner, w, 4 * w], rtol=1e-14, atol=1e-30)
    assert r[3] == pytest.approx(3 * w / 16, rel=1e-14)
    assert r[2] == pytest.approx(2 * w * (1 / 64 - 1 / 512), rel=1e-14)
    e2 = jax.grad(jax.grad(lambda zz: F.contact_ramp(zz, w) ** 2))
    for edge, value in ((-w, 0.0), (w, 2.0)):
        for side in (-1e-9, 1e-9):
            assert float(e2(edge * (1 + side))) == pytest.approx(value, abs=1e-6)
    k2 = jax.grad(jax.grad(lambda zz: F.contact_ramp(zz, 0.0) ** 2))
    assert float(k2(-1e-12)) == 0.0 and float(k2(1e-12)) == 2.0
    np.testing.assert_array_equal(np.asarray(F.contact_ramp(z, 0.0)), np.maximum(z, 0.0))
    assert np.all(np.isfinite(np.asarray(jax.vmap(jax.grad(F.contact_ramp))(z, 0.0 * z))))
    assert float(model.contact_width) == F.CONTACT_WIDTH
    tip = jnp.array([0.5 * float(HOOK.length), 20e-9, 0.0])
    x = model.rod.x_ref.at[-1].set(tip)
    kinked = eqx.tree_at(lambda m: m.contact_width, model, jnp.asarray(0.0))
    assert float(contact_energy(model, x)) == pytest.approx(
        float(contact_energy(kinked, x)), rel=1e-12
    )
    assert float(contact_energy(model, x)) > 0
    assert float(contact_energy(model, model.rod.x_ref)) == 0.0
    with pytest.raises(ValueError, match="contact_width"):
        F.flick_swimmer(n_hook=4, n_flagellum=4, n_body=60, contact_width=-1e-10)


def test_contact_jacobian_equals_the_differentiated_forces(model):
    """`contact_jacobian` (closed-form 3 x 3 blocks) against jax.jacfwd of `contact_forces`
    (forward over reverse differentiation of the energy) and against central differences of
    the forces, at a shape with every kind of contact: the flagellum's tip 20 nm beside the
    hook's middle (overlaps beyond the rounding), the node before it 0.1 nm into a hook
    node's reach (inside the rounding, w = 0.2 nm) and a flagellum node 5 nm into the body's
    side; with the default rounding and with the kinked onset (w = 0). Round-off tolerance
    (1e-11 of the largest entry); zero at the contact-free reference shape."""
    import jax

    from jaxflick.flick._model import contact_forces, contact_jacobian

    x0 = model.rod.x_ref
    assert float(jnp.max(jnp.abs(contact_jacobian(model, x0)))) == 0.0
    rsum = float(HOOK.radius) + float(FL.filament_radius)
    hook_mid = np.asarray(x0[model.n_hook // 2])
    body = CellBody()
    x = (
        x0.at[-1]
        .set(jnp.asarray(hook_mid + [0.0, 20e-9, 0.0]))
        .at[-2]
        .set(jnp.asarray(hook_mid + [0.0, 0.0, rsum - 1e-10]))
        .at[-6]
        .set(jnp.array([-float(body.a), float(body.b) - 5e-9, 0.0]))
    )
    kinked = eqx.tree_at(lambda m: m.contact_width, model, jnp.asarray(0.0))
    for m in (model, kinked):
        ref = jax.jacfwd(lambda xx: contact_forces(m, xx).reshape(-1))(x).reshape(x.size, -1)
        jac = np.asarray(contact_jacobian(m, x))
        scale = float(jnp.max(jnp.abs(ref)))
        assert scale > 0
        np.testing.assert_allclose(jac, np.asarray(ref), rtol=0, atol=1e-11 * scale)
    # central differences of the forces (rounded onset: smooth; step 1e-13 m, far below
    # the rounding width)
    h = 1e-13
    for col in (3 * (x.shape[0] - 1) + 1, 3 * (x.shape[0] - 2) + 2, 3 * (x.shape[0] - 6) + 1):
        e = jnp.zeros(x.size).at[col].set(h).reshape(x.shape)
        fd = (contact_forces(model, x + e) - contact_forces(model, x - e)).reshape(-1) / (2 * h)
        jc = np.asarray(contact_jacobian(model, x))[:, col]
        np.testing.assert_allclose(jc, np.asarray(fd), rtol=0, atol=1e-6 * np.abs(jc).max())


@pytest.mark.validation
def test_contact_forces_are_internal_and_repel(model):
    """No contact in the reference; the flagellum's tip put 20 nm beside the hook's middle is
    repelled by the hook nodes it overlaps (k x overlap each, along the pair's line; the
    pair forces sum to zero with zero torque), and a node put into the body is pushed out
    along the body's normal with k x depth."""
    from jaxflick.flick._model import contact_energy, contact_forces

    x0 = model.rod.x_ref
    assert float(contact_energy(model, x0)) == 0.0
    nh = model.n_hook
    k = float(model.contact_stiffness)
    rsum = float(HOOK.radius) + float(FL.filament_radius)
    tip = np.array([0.5 * float(HOOK.length), 20e-9, 0.0])
    x = x0.at[-1].set(jnp.asarray(tip))
    f = np.asarray(contact_forces(model, x))
    hook = np.asarray(x0[: nh + 1])
    d = tip - hook
    dist = np.linalg.norm(d, axis=1)
    over = np.maximum(rsum - dist, 0.0)
    assert np.sum(over > 0) == 3  # the hook nodes at 40, 50 and 60 nm
    expect = np.sum(k * over[:, None] * d / dist[:, None], 0)
    np.testing.assert_allclose(f[-1], expect, rtol=1e-9)
    np.testing.assert_allclose(
        f[: nh + 1], -k * over[:, None] * d / dist[:, None], rtol=1e-9, atol=1e-30
    )
    np.testing.assert_allclose(np.sum(f, 0), 0.0, atol=1e-12 * np.abs(expect).max())
    np.testing.assert_allclose(np.sum(np.cross(np.asarray(x), f), 0), 0.0, atol=1e-24)
    # the contact loads are internal: the swimmer stays force- and torque-free with them
    n = model.n_nodes - 1
    v = F.initial_state(model, 0.0)
    v = v.at[8 + 3 * (n - 1) : 8 + 3 * n].set(jnp.asarray(tip) / 1e-6)  # psi = 0: body axes
    assert np.all(F.balance_residual(model, 0.0, v) < 1e-8)
    # a flagellum node 5 nm inside the body's side (y = b - 5 nm, x = -a): pushed along +y
    body = CellBody()
    xb = x0.at[-1].set(jnp.array([-float(body.a), float(body.b) - 5e-9, 0.0]))
    fb = contact_forces(model, xb)
    rf = float(FL.filament_radius)
    assert float(fb[-1, 1]) == pytest.approx(k * (5e-9 + rf), rel=1e-6)
    assert abs(float(fb[-1, 0])) < 1e-6 * float(fb[-1, 1])


def test_rigid_flagellum_swimmer_is_built_from_the_models_discretization():
    """`rigid_flagellum_swimmer` at hook 6, flagellum 6, body 60: R_c equals the body points'
    surface-Stokeslet resistance (`stokes.dense_resistance`, another route than the model's
    stored inverse) to 1e-10; R_f equals the rigid resistance K^T M^-1 K of the flagellum
    nodes alone (hook nodes dropped from the centreline mobility) about the hook's end,
    solved here unscaled, to 1e-8; the motor is the model's."""
    m = F.flick_swimmer(n_hook=6, n_flagellum=6, n_body=60, motor=Motor(T_MOTOR))
    sw = F.rigid_flagellum_swimmer(m)
    rc = stokes.dense_resistance(m.body_points, m.body_eps, FLUID.viscosity)
    assert np.allclose(sw.body_resistance, rc, rtol=1e-10, atol=1e-10 * np.abs(rc).max())
    x = np.asarray(m.rod.x_ref)
    mob = np.asarray(m.coupling.mobility(jnp.asarray(x), None))[36:, 36:]
    k = np.asarray(rigid_node_modes(jnp.asarray(x[6:]), jnp.asarray(x[6])))
    rf = k.T @ np.linalg.solve(mob, k)
    scale = np.sqrt(np.outer(np.diag(rf), np.diag(rf)))
    assert np.max(np.abs(np.asarray(sw.flagellum_resistance) - rf) / scale) < 1e-8
    assert float(sw.motor.torque) == T_MOTOR


def test_without_interaction_body_and_rod_move_in_their_own_flows():
    """`interaction=False` (hook 6, flagellum 6, body 60): the Schur matrices hold no
    coupling (G = 0, M_eff = the rod's own mobility), and the rigid swimmer's 7 x 7
    resistance (`rigid_swimmer`, whole-mobility route) is the sum of the body's and the
    rod's own rigid resistances about the joint plus the rod's spin column, built here from
    the separate blocks, to 1e-8; with the interaction the swimming speed differs."""
    kw = dict(n_hook=6, n_flagellum=6, n_body=60, motor=Motor(T_MOTOR))
    m0 = F.flick_swimmer(interaction=False, **kw)
    x = m0.rod.x_ref
    hm = F.hydro_matrices(m0, x)
    mob = m0.coupling.mobility(x, None)
    assert float(jnp.max(jnp.abs(hm.g))) == 0.0
    assert np.allclose(hm.m_eff, 0.5 * (mob + mob.T), rtol=0, atol=1e-12 * float(jnp.max(mob)))
    rb = stokes.dense_resistance(m0.body_points, m0.body_eps, FLUID.viscosity)
    kr = np.asarray(rigid_node_modes(x, jnp.zeros(3)))
    ex = np.tile([1.0, 0, 0], (x.shape[0], 1))
    spin = np.concatenate([np.cross(ex, np.asarray(x)), ex], 1)
    basis = np.concatenate([kr, spin.reshape(-1, 1)], 1)
    r7 = basis.T @ np.linalg.solve(np.asarray(mob), basis)
    r7[:6, :6] += np.asarray(rb)
    got = np.asarray(F.rigid_swimmer(m0).R7)
    scale = np.sqrt(np.outer(np.diag(r7), np.diag(r7)))
    assert np.max(np.abs(got - r7) / scale) < 1e-8
    m1 = F.flick_swimmer(**kw)
    assert abs(float(F.rigid_swimmer(m1).speed / F.rigid_swimmer(m0).speed) - 1) > 0.01
    with pytest.raises(ValueError, match="interaction"):
        F.flick_swimmer(interaction=1, **kw)
