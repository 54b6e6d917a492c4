"""The rod's hydrodynamic coupling (jaxflick.rod.CentrelineCoupling and the segment coupling):
sub-point quadrature vs a direct pair sum, bad input, couplings (a) and (b) compared."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxflick  # noqa: F401  (float64)
from jaxflick import rod as R
from jaxflick.params import Flagellum

FL = Flagellum()
MU = 1e-3
EPS = 3 * float(FL.filament_radius)
A = float(FL.filament_radius)


def _np_kernels(h, e):
    """Regularized Stokeslet, rotlet, dipole (Cortez et al. 2005; Olson, Lim & Cortez 2013)
    written out in NumPy for one pair offset h (3,) and blob size e."""
    r2, d = h @ h, h @ h + e**2
    s = ((r2 + 2 * e**2) * np.eye(3) + np.outer(h, h)) / (8 * np.pi * d**1.5)
    cx = np.array([[0, -h[2], h[1]], [h[2], 0, -h[0]], [-h[1], h[0], 0]])
    r = -0.5 * (2 * r2 + 5 * e**2) / (8 * np.pi * d**2.5) * cx
    d1 = (10 * e**4 - 7 * e**2 * r2 - 2 * r2**2) / (8 * np.pi * d**3.5)
    d2 = (21 * e**2 + 6 * r2) / (8 * np.pi * d**3.5)
    return s, r, 0.25 * (d1 * np.eye(3) + d2 * np.outer(h, h))


def _direct_quadrature_mobility(x, ds, eps, counts, points=None, points_eps=None):
    """Reference by explicit loops: node k's load spread over its arclength share
    [s_k - ds_{k-1}/2, s_k + ds_k/2] at counts[k] bin midpoints along the chords (at the
    node itself if ds is None), each block the mean of the kernels over both nodes' points
    with pair eps sqrt((e_i^2 + e_j^2) / 2); with `points`, the (6n, 3 n_p) coupling."""
    x, eps = np.asarray(x), np.asarray(eps)
    n = x.shape[0]
    quad = []
    for k in range(n):
        if ds is None:
            quad.append([x[k]])
            continue
        back = 0.5 * ds[k - 1] if k > 0 else 0.0
        ahead = 0.5 * ds[k] if k < n - 1 else 0.0
        pts = []
        for b in range(counts[k]):
            s = -back + (back + ahead) * (b + 0.5) / counts[k]
            if s >= 0:
                pts.append(x[k] + s * (x[k + 1] - x[k]) / ds[k] if k < n - 1 else x[k])
            else:
                pts.append(x[k] + s * (x[k] - x[k - 1]) / ds[k - 1])
        quad.append(pts)

    def e(a, b):
        return np.sqrt(0.5 * (a**2 + b**2))

    if points is None:
        m = np.zeros((6 * n, 6 * n))
        for i in range(n):
            for j in range(n):
                blk = np.zeros((6, 6))
                for pa in quad[i]:
                    for pb in quad[j]:
                        st, r, dp = _np_kernels(pa - pb, e(eps[i], eps[j]))
                        blk += np.block([[st, r], [r, dp]])
                m[6 * i : 6 * i + 6, 6 * j : 6 * j + 6] = blk / (len(quad[i]) * len(quad[j]))
        return m / MU
    m = np.zeros((6 * n, 3 * len(points)))
    for i in range(n):
        for j, (pb, eb) in enumerate(zip(points, points_eps)):
            blk = np.zeros((6, 3))
            for pa in quad[i]:
                st, r, _ = _np_kernels(pa - pb, e(eps[i], eb))
                blk += np.concatenate([st, r])
            m[6 * i : 6 * i + 6, 3 * j : 3 * j + 3] = blk / len(quad[i])
    return m / MU


def test_centreline_quadrature_matches_direct_pair_sum():
    """Per-node eps and per-node quadrature counts (mixed, so several count groups) vs an
    explicit loop over node pairs and their quadrature points (`_direct_quadrature_mobility`),
    for the rod-rod mobility and the coupling to outside point forces: equal to 1e-12."""
    rod = R.helix_rod(FL, 5)
    rng = np.random.default_rng(3)
    x = rod.x_ref + 2e-8 * rng.standard_normal(rod.x_ref.shape)
    ds = np.full(5, float(rod.ds)) * (1 + 0.2 * rng.random(5))
    eps = EPS * (1 + 0.5 * rng.random(6))
    counts = (1, 3, 1, 2, 3, 2)
    cp = R.CentrelineCoupling(viscosity=MU, eps=eps, ds=ds, n_sub=counts)
    ref = _direct_quadrature_mobility(x, ds, eps, counts)
    got = np.asarray(eqx.filter_jit(lambda c, y: c.mobility(y, None))(cp, x))
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    pts = 1e-6 * rng.standard_normal((4, 3))
    pe = EPS * (1 + rng.random(4))
    ref_p = _direct_quadrature_mobility(x, ds, eps, counts, pts, pe)
    got_p = np.asarray(eqx.filter_jit(type(cp).point_mobility)(cp, x, pts, pe))
    np.testing.assert_allclose(got_p, ref_p, rtol=1e-12, atol=1e-12 * np.abs(ref_p).max())
    # one count for all nodes, and the defaults (scalar eps, one point per node)
    cp1 = R.CentrelineCoupling(viscosity=MU, eps=eps, ds=ds, n_sub=2)
    ref1 = _direct_quadrature_mobility(x, ds, eps, (2,) * 6)
    np.testing.assert_allclose(cp1.mobility(x, None), ref1, rtol=1e-12, atol=1e-12 * ref1.max())
    ref0 = _direct_quadrature_mobility(x, None, np.full(6, EPS), (1,) * 6)
    got0 = R.CentrelineCoupling(viscosity=MU, eps=EPS).mobility(x, None)
    np.testing.assert_allclose(got0, ref0, rtol=1e-12, atol=1e-12 * ref0.max())
    assert R.quadrature_counts(ds, eps) == tuple(
        int(max(1, np.ceil(max(a, b) / e))) for a, b, e in zip(np.r_[0, ds], np.r_[ds, 0], eps)
    )


def test_centreline_quadrature_bad_input():
    with pytest.raises(ValueError, match="ds"):
        R.CentrelineCoupling(viscosity=MU, eps=EPS, n_sub=3)
    with pytest.raises(ValueError, match="n_sub"):
        R.CentrelineCoupling(viscosity=MU, eps=EPS, ds=1e-7, n_sub=0)


@pytest.mark.slow
def test_segment_coupling_vs_centreline():
    """Same configuration and loads: velocities from (a) cylinders and (b) centreline."""
    rod = R.helix_rod(FL, 12)
    cpb = R.CentrelineCoupling(viscosity=MU, eps=EPS)
    ds = float(rod.ds)
    cpa = R.SegmentCoupling(
        viscosity=MU,
        radius=A,
        length=ds,
        eps=R.SegmentCoupling.default_eps(A, ds, 6, 4),
        n_around=6,
        n_rings=4,
    )
    base = R.PrecessingRotation(omega=2 * np.pi * 100, cone_angle=0.3, precession_rate=125.0)
    st = R.initial_state(rod, base, 0.0)
    ua, wa, _, _ = R.velocities(rod, cpa, base, 0.0, st.x, st.q)
    ub, wb, _, _ = R.velocities(rod, cpb, base, 0.0, st.x, st.q)
    ra = R.rigid_resistance(cpa, st.x, st.q, st.x[0])
    rb = R.rigid_resistance(cpb, st.x, st.q, st.x[0])
    rel = np.abs(np.diag(ra) / np.diag(rb) - 1)
    print(f"\nrigid resistance diag (a)/(b) - 1: {np.round(np.diag(ra) / np.diag(rb) - 1, 3)}")
    print(
        f"velocity difference |u_a - u_b| / |u_b|: "
        f"{float(jnp.linalg.norm(ua - ub) / jnp.linalg.norm(ub)):.3f}"
    )
    # measured: (a) is 37-60% more resistive than (b) at these discretizations (6 x 4 surface
    # points per segment, eps = half their spacing; centreline eps = 3a); asserted: within 2x
    assert np.all(rel < 1.0)


@pytest.mark.slow
def test_couplings_a_and_b_over_the_same_motion():
    """Same rod (helix, N = 10), same base motion (precession: spin 100 Hz, cone 0.3 rad,
    precession at spin/10), same window (half a revolution, from the rigid configuration),
    coupling (a) (6 x 3 surface Stokeslets per segment) vs (b) (centreline, eps = 3a).

    Measured (2 cores): |r - r0|_a / |r - r0|_b rises from 0.97 to 1.18 over the window and the
    deformations differ by 10-21% (relative L2 over the nodes). Why: the deflection is set by
    drag against bending stiffness, and (a)'s rigid resistance is 43-64% larger on the diagonal
    (a different effective filament thickness: surface blobs of eps_s ~ 31 nm on the 16 nm
    cylinder vs centreline blobs of 48 nm). Early on the deflection is set by how the base
    reaction drags the rest of the rod (the non-local part of the mobility, similar in both);
    the lowest bending mode relaxes in several revolutions, after which the ratio approaches
    the resistance ratio: a 3-revolution run (benchmarks/results_rod.md) gives 1.45-1.59 from
    the second revolution on, shapes 45-61% apart. Asserted:
    the same deformation pattern (cosine of the two node-deviation fields > 0.99 at the end;
    measured 0.9997: the two differ mainly in magnitude) and 0.9 <= ratio <= the largest
    diagonal resistance ratio at every save time.
    """
    rod = R.helix_rod(FL, 10)
    ds = float(rod.ds)
    cpb = R.CentrelineCoupling(viscosity=MU, eps=EPS)
    cpa = R.SegmentCoupling(
        viscosity=MU, radius=A, length=ds, eps=R.SegmentCoupling.default_eps(A, ds, 6, 3)
    )
    rev = 1e-2
    om = 2 * np.pi / rev
    base = R.PrecessingRotation(omega=om, cone_angle=0.3, precession_rate=om / 10)
    ts = jnp.linspace(0.0, 0.5 * rev, 11)
    st = R.initial_state(rod, base, 0.0)
    diag = np.diag(R.rigid_resistance(cpa, st.x, st.q, st.x[0])) / np.diag(
        R.rigid_resistance(cpb, st.x, st.q, st.x[0])
    )
    sols = {name: R.simulate(rod, cp, base, ts) for name, cp in (("a", cpa), ("b", cpb))}
    rig = np.asarray(jax.vmap(lambda t: R.rigid_state(rod, base, t).x)(ts))
    dev = {k: (np.asarray(s.x) - rig).reshape(len(ts), -1) for k, s in sols.items()}
    da = np.asarray(R.endpoint_displacement(rod, base, sols["a"]))[1:]
    db = np.asarray(R.endpoint_displacement(rod, base, sols["b"]))[1:]
    ratio = da / db
    shape = np.linalg.norm(dev["a"] - dev["b"], axis=1)[1:] / np.linalg.norm(dev["b"], axis=1)[1:]
    cos = np.dot(dev["a"][-1], dev["b"][-1]) / (
        np.linalg.norm(dev["a"][-1]) * np.linalg.norm(dev["b"][-1])
    )
    print(
        f"\nrigid resistance diag (a)/(b): {np.round(diag, 3)}\n"
        f"t / rev: {np.round(np.asarray(ts[1:]) / rev, 2)}\n"
        f"|r - r0| (b) nm: {np.round(db * 1e9, 1)}\n|r - r0| (a) nm: {np.round(da * 1e9, 1)}\n"
        f"ratio (a)/(b): {np.round(ratio, 3)}\nshape difference |dev_a - dev_b| / |dev_b|: "
        f"{np.round(shape, 3)}; cosine at the end {cos:.4f}; steps a {int(sols['a'].num_steps)},"
        f" b {int(sols['b'].num_steps)}"
    )
    assert cos > 0.99
    assert np.all(ratio >= 0.9) and np.all(ratio <= diag.max())


def test_default_centreline_coupling_matches_slender_body_theory():
    """`rod.centreline_coupling` (eps = 1.65 a, each node's load spread over its arclength)
    on a rigid helix of 30 segments (a = 0.063 R, axial length 20.6 R, pitch 9.81 R, the
    helix of benchmarks/helix.py) against slender-body theory, an independent model: A11,
    A12, A22 within 3% (measured +0.6%, -1.1%, +1.9%; both are within 2% of the converged
    surface tube, benchmarks/results_helix.md). One blob per node at eps = 3 a, the
    coupling the Fig 4 stage used before, has half the thrust coupling A12."""
    from helpers import STUDY_A, STUDY_AXIAL, STUDY_LENGTH, study_helix

    from jaxflick import sbt

    mu, a, length = 1e-3, STUDY_A, STUDY_LENGTH
    mid = jnp.array([STUDY_AXIAL / 2, 0.0, 0.0])
    ref = np.asarray(sbt.resistance(study_helix, a, mu, length=length, about=mid, n=32))
    s = jnp.linspace(0.0, length, 31)
    x = jax.vmap(study_helix)(s)
    rod = R.rod_from_shape(
        x, jnp.gradient(x, axis=0), EI=1e-24, GJ=1e-24, EA=1e-10, GA=1e-10, radius=a
    )
    q = jnp.tile(jnp.array([1.0, 0, 0, 0]), (31, 1))

    def coefficients(cp):
        r6 = np.asarray(R.rigid_resistance(cp, x, q, mid))
        return np.array([r6[0, 0], 0.5 * (r6[0, 3] + r6[3, 0]), r6[3, 3]])

    want = np.array([ref[0, 0], 0.5 * (ref[0, 3] + ref[3, 0]), ref[3, 3]])
    cp = R.centreline_coupling(rod, mu)
    assert cp.n_sub == R.quadrature_counts(np.full(30, length / 30), 1.65 * a)
    np.testing.assert_allclose(coefficients(cp), want, rtol=0.03)
    bare = coefficients(R.CentrelineCoupling(viscosity=mu, eps=3 * a))
    assert bare[1] / want[1] < 0.6
    with pytest.raises(ValueError, match="eps_factor"):
        R.centreline_coupling(rod, mu, eps_factor=0.1)
    with pytest.raises(ValueError, match="n_sub"):
        R.centreline_coupling(rod, mu, n_sub="gauss")
