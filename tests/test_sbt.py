"""Slender-body theory (jaxflick.sbt) against closed forms, its own convergence, and Stokeslets."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import STUDY_A, STUDY_AXIAL, STUDY_LENGTH, STUDY_R, central_difference, study_helix

from jaxflick import Flagellum, Fluid, sbt, stokes

MU = 1e-3
A_FIL, LENGTH = STUDY_A, STUDY_LENGTH
MID = jnp.array([STUDY_AXIAL / 2, 0.0, 0.0])


def _line(s):
    return jnp.stack([s, 0.0 * s, 0.0 * s])


def _helix_r(n, **kw):
    return sbt.resistance(study_helix, A_FIL, MU, length=LENGTH, about=MID, n=n, **kw)


@pytest.mark.parametrize("ratio", [0.03, 0.01, 0.003])
def test_straight_spheroid_matches_exact(ratio):
    """Spheroid of semi-axes l and b = ratio l: the four drags within ratio^2 ln(2 / ratio).

    The spheroidal profile makes Johnson's local logarithm uniform; the exact drags (Oberbeck,
    Chwang & Wu 1975, `stokes.spheroid_coefficients`) differ from the slender-body ones by
    relative O(ratio^2 ln ratio) terms (the expansion of ln((1+e)/(1-e)) and of 1 + e^2).
    """
    half = 1e-6
    b = ratio * half
    # A scalar radius r0 with ends="spheroid" is the spheroid of maximal radius (e / 2) r0.
    r = sbt.resistance(_line, 2 * b / np.e, MU, length=2 * half, about=jnp.array([half, 0, 0]), n=6)
    fp, fn, tp, tn = (float(v) for v in stokes.spheroid_coefficients(half, b, MU))
    got = np.array([r[0, 0], r[1, 1], r[3, 3], r[4, 4]])
    want = np.array([fp, fn, tp, tn])
    tol = ratio**2 * np.log(2 / ratio)
    np.testing.assert_array_less(np.abs(got / want - 1), tol)
    # off-diagonal couplings of a straight rod about its centre vanish
    assert np.max(np.abs(r - jnp.diag(jnp.diag(r)))) < 1e-12 * np.max(np.abs(r))


def test_spheroid_error_is_second_order():
    """Axial-drag error ratio between b/l = 0.03 and 0.01: ~ (3)^2 x the log ratio."""
    errs = []
    for ratio in (0.03, 0.01):
        b = ratio * 1e-6
        r = sbt.resistance(_line, 2 * b / np.e, MU, length=2e-6, about=jnp.array([1e-6, 0, 0]), n=6)
        fp = float(stokes.spheroid_coefficients(1e-6, b, MU)[0])
        errs.append(abs(float(r[0, 0]) / fp - 1))
    order = np.log(errs[0] / errs[1]) / np.log(3.0)
    assert 1.7 < order < 2.3, order


def test_helix_convergence_and_symmetry():
    """Convergence in n (nodes) for the study helix; the raw R is symmetric to the
    discretization error; R about another point is the shifted matrix."""
    ref = _helix_r(16, symmetrize=False)
    r8 = _helix_r(8, symmetrize=False)
    r12 = _helix_r(12, symmetrize=False)
    scale = jnp.abs(jnp.diag(ref))
    e8 = float(jnp.max(jnp.abs(jnp.diag(r8) - jnp.diag(ref)) / scale))
    e12 = float(jnp.max(jnp.abs(jnp.diag(r12) - jnp.diag(ref)) / scale))
    # Measured (benchmarks/results_helix.md): 2.0e-3 at n = 8, 2.6e-4 at n = 12.
    assert e8 < 1e-2 and e12 < 1e-3 and e12 < e8 / 4
    asym = float(jnp.max(jnp.abs(ref - ref.T)) / jnp.max(jnp.abs(ref)))
    assert asym < 1e-6
    other = jnp.array([0.0, 0.3 * STUDY_R, 0.0])
    moved = sbt.resistance(study_helix, A_FIL, MU, length=LENGTH, about=other, n=16)
    shifted = stokes.shift_resistance(0.5 * (ref + ref.T), MID, other)
    np.testing.assert_allclose(moved, shifted, rtol=1e-9, atol=1e-9 * float(jnp.max(scale)))
    assert stokes.is_spd(moved)


@pytest.mark.validation
def test_helix_convergence_order():
    """Exponential convergence in n of the whole 6 x 6 (study helix): the error against
    n = 32 falls by a fitted factor exp(-beta) per node, beta > 0.4, down to 1e-8 at n = 24."""
    ref = np.asarray(_helix_r(32))
    scale = np.abs(np.diag(ref))[:, None] ** 0.5 * np.abs(np.diag(ref))[None, :] ** 0.5
    ns = np.array([6, 8, 10, 12, 16, 20, 24])
    errs = np.array([np.max(np.abs(np.asarray(_helix_r(int(n))) - ref) / scale) for n in ns])
    beta = -np.polyfit(ns, np.log(errs), 1)[0]
    assert beta > 0.4 and errs[-1] < 1e-8, (beta, errs)


def test_sampled_points_match_function_and_vmap():
    """Points sampled uniformly in arclength (cubic interpolation) give the function's R; vmap
    over two centrelines equals two separate calls (scaling the points by 1.1 scales R)."""
    s = np.linspace(0.0, LENGTH, 1025)
    pts = np.asarray(jax.vmap(study_helix)(jnp.asarray(s)))
    ref = _helix_r(12)
    both = jnp.stack([pts, pts * 1.1])
    out = jax.vmap(lambda p: sbt.resistance(p, A_FIL, MU, about=MID, n=12))(both)
    np.testing.assert_allclose(out[0], ref, rtol=1e-5, atol=1e-5 * float(jnp.max(jnp.abs(ref))))
    # 1.1 x the geometry with the same radius: compare with the function path, scaled helix
    big = sbt.resistance(
        lambda q: 1.1 * study_helix(q / 1.1), A_FIL, MU, length=1.1 * LENGTH, about=1.1 * MID, n=12
    )
    np.testing.assert_allclose(out[1], big, rtol=1e-5, atol=1e-5 * float(jnp.max(jnp.abs(big))))


def _short_helix(length=2.4e-6):
    # Pitch 4 R, filament radius 0.1 R, about 2.5 turns (Higdon taper as in the package).
    return Flagellum(pitch=0.56e-6, helix_radius=0.14e-6, filament_radius=0.014e-6, length=length)


@pytest.mark.validation
def test_helix_close_to_default_stokeslet_tube():
    """SBT against the surface-Stokeslet tube at the package default (7 points per ring,
    eps = 0.44 x spacing) for a thick (a = 0.1 R), short helix: axial and transverse drag
    and axial torque within 4% (measured 2.4%, 3.1%, 2.4%), the thrust coupling A12 within
    6% (measured 4.3%; with the former 0.35 x spacing 7.4%, the tube's own O(h) error, which
    extrapolation removes, see the validation test below)."""
    fl, fluid = _short_helix(), Fluid()
    r_sbt = np.asarray(sbt.flagellum_resistance(fl, fluid, n=12))
    r_tube = np.asarray(stokes.flagellum_resistance(fl, fluid, cache=False))
    for (i, j), tol in {(0, 0): 0.04, (1, 1): 0.04, (3, 3): 0.04, (0, 3): 0.06}.items():
        assert abs(r_sbt[i, j] / r_tube[i, j] - 1) < tol, (i, j, r_sbt[i, j], r_tube[i, j])


@pytest.mark.validation
def test_helix_matches_extrapolated_stokeslet_tube():
    """SBT within 6% of the surface-Stokeslet tube extrapolated linearly in the spacing from
    7 and 10 points per ring (its error is O(h), benchmarks/results_helix.md). Measured:
    translations 1.4-1.8% low, A12 2.2% high, A22 0.2%, rotation about the transverse axes
    through the attachment end 4.6-5.2% low (SBT's equivalent spheroid carries less force
    near the blunt ends than the open tube)."""
    fl, fluid = _short_helix(), Fluid()
    r_sbt = np.asarray(sbt.flagellum_resistance(fl, fluid, n=24))
    tubes = [
        np.asarray(stokes.flagellum_resistance(fl, fluid, n_per_ring=m, cache=False))
        for m in (7, 10)
    ]
    r_tube = (10 * tubes[1] - 7 * tubes[0]) / 3  # spacing h ~ 1/m, R(h) = R(0) + c h
    for i, j in [(0, 0), (0, 3), (3, 3), (1, 1), (4, 4)]:
        assert abs(r_sbt[i, j] / r_tube[i, j] - 1) < 0.06, (i, j, r_sbt[i, j], r_tube[i, j])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(n=3), "n = 3"),
        (dict(length=None), "length = None"),
        (dict(ends="round"), "ends = 'round'"),
        (dict(radius=-1e-9), "radius"),
        (dict(radius=0.2e-6, length=1e-6), "radius / length"),
        (dict(viscosity=0.0), "viscosity"),
        (dict(radius=5.15e-8), "too high"),
        (dict(about=jnp.zeros(2)), "about"),
    ],
)
def test_bad_input_raises(kwargs, match):
    args = dict(radius=1e-9, viscosity=MU, length=1e-6, n=6)
    args.update(kwargs)
    radius, viscosity = args.pop("radius"), args.pop("viscosity")
    with pytest.raises(ValueError, match=match):
        sbt.resistance(_line, radius, viscosity, **args)


def test_bad_points_raise():
    with pytest.raises(ValueError, match="shape"):
        sbt.resistance(np.zeros((10, 2)), 1e-9, MU)
    uneven = np.stack([np.r_[0.0, 1, 2, 3, 10] * 1e-7, np.zeros(5), np.zeros(5)], 1)
    with pytest.raises(ValueError, match="uniformly in arclength"):
        sbt.resistance(uneven, 1e-9, MU)


def test_finite_part_matrix_matches_quadrature():
    """The nodal finite-part operator int (f(x') - f(x)) / |x - x'| dx' (exact on Legendre
    modes, -2 H_k) against adaptive quadrature for a smooth non-polynomial f."""
    from scipy.integrate import quad

    t, _, fp, *_ = sbt._tables(24, 4)
    f = lambda x: np.exp(np.sin(2 * x))  # noqa: E731
    got = fp @ f(t)
    for i in (0, 5, 12, 23):
        x = t[i]
        g = lambda y, x=x: (f(y) - f(x)) / abs(x - y)  # noqa: E731
        want = quad(g, -1, x, limit=200)[0] + quad(g, x, 1, limit=200)[0]
        assert abs(got[i] - want) < 1e-8 * max(1.0, abs(want)), (i, got[i], want)


def test_gradient_matches_finite_difference():
    """d A12 / d(filament radius) of the study helix by jax.grad against a central difference."""

    def a12(r):
        return sbt.resistance(study_helix, r, MU, length=LENGTH, about=MID, n=8)[0, 3]

    g = float(jax.grad(a12)(A_FIL))
    fd = float(central_difference(lambda r: float(a12(r)), A_FIL))
    assert abs(g / fd - 1) < 1e-6, (g, fd)
