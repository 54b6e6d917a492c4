"""Assembly, matrix-free operator, resistance matrices vs closed forms, gradients, bad input.

Also: Fig 1's panel, `jaxflick loads` and the hydrodynamics reproduce stage.
"""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import (
    STUDY_A,
    STUDY_AXIAL,
    STUDY_LENGTH,
    STUDY_R,
    central_difference,
    convergence_order,
    study_helix,
)
from matplotlib.figure import Figure

from jaxflick import CellBody, Flagellum, Fluid, mesh, rft, stokes
from jaxflick.cli import main
from jaxflick.hook import critical_loads
from jaxflick.params import EI_EULER_SON, EI_UNWOUND
from jaxflick.plots import fig1_mean

MU = 1e-3


def _sphere(n, a=1e-6, ratio=stokes.BODY_EPS_RATIO):
    pts, _, h = mesh.ellipsoid(a, a, n)
    return pts, ratio * h


def test_dense_matches_numpy_broadcast():
    pts, eps = _sphere(60)
    g = np.asarray(stokes.assemble(pts, eps))
    p = np.asarray(pts)
    d = p[:, None, :] - p[None, :, :]
    r2 = np.sum(d**2, -1)
    den = (r2 + eps**2) ** 1.5
    h1 = (r2 + 2 * eps**2) / (8 * np.pi * den)
    h2 = 1 / (8 * np.pi * den)
    ref = (
        h1[:, :, None, None] * np.eye(3) + h2[:, :, None, None] * d[..., :, None] * d[..., None, :]
    )
    ref = ref.transpose(0, 2, 1, 3).reshape(180, 180)
    np.testing.assert_allclose(g, ref, rtol=1e-13, atol=1e-13 * np.abs(ref).max())
    np.testing.assert_allclose(g, g.T, rtol=0, atol=1e-14 * np.abs(g).max())


def test_assembly_memory_no_large_temporaries():
    pts, eps = _sphere(300)
    e = jnp.full((300,), eps)
    compiled = stokes._assembly._assemble.lower(pts, e).compile()
    mem = compiled.memory_analysis()
    mat = (900**2) * 8
    print(
        f"assembly N=300: output {mem.output_size_in_bytes} B, temp {mem.temp_size_in_bytes} B,"
        f" matrix {mat} B"
    )
    assert mem.temp_size_in_bytes <= mat


@pytest.mark.validation
def test_dense_vs_matrix_free():
    pts, eps = _sphere(150)
    e = jnp.linspace(0.8, 1.2, 150) * eps  # per-point eps: the pair rule keeps G symmetric
    g = stokes.assemble(pts, e)
    np.testing.assert_allclose(g, g.T, rtol=0, atol=1e-14 * float(jnp.abs(g).max()))
    f = jax.random.normal(jax.random.PRNGKey(0), (450,))
    np.testing.assert_allclose(
        stokes.matvec(pts, e, f, block=64),
        g @ f,
        rtol=1e-12,
        atol=1e-12 * float(jnp.abs(g @ f).max()),
    )
    np.testing.assert_allclose(
        stokes.operator(pts, e, block=64).mv(f),
        g @ f,
        rtol=1e-12,
        atol=1e-12 * float(jnp.abs(g @ f).max()),
    )
    rhs = stokes.rigid_modes(pts, jnp.zeros(3))[:, :2] * MU
    x_dense = stokes.solve(pts, e, rhs)
    x_gm = stokes.solve(pts, e, rhs, method="gmres", rtol=1e-14, block=64)
    err = float(jnp.max(jnp.abs(x_gm - x_dense)) / jnp.max(jnp.abs(x_dense)))
    print(f"dense vs GMRES relative difference {err:.1e}")
    assert err < 1e-10
    r_d = stokes.resistance(pts, e, MU)
    r_g = stokes.resistance(pts, e, MU, method="gmres")
    assert float(jnp.max(jnp.abs(r_d - r_g)) / jnp.max(jnp.abs(r_d))) < 1e-10


def _short_helix_tube(n_per_ring=6, n_rings=50, a=0.063e-6):
    """A few hundred points on a tube around a short helix (radius 1 um, pitch 9.81 um)."""
    k = 2 * np.pi / 9.81e-6
    c = 1 / np.sqrt(1 + (k * 1e-6) ** 2)
    x = np.linspace(0.0, 2 * np.pi * a / n_per_ring * (n_rings - 1), n_rings) * c
    cen = np.stack([x, 1e-6 * np.cos(k * x), -1e-6 * np.sin(k * x)], 1)
    tan = np.stack(
        [np.full_like(x, c), -k * c * 1e-6 * np.sin(k * x), -k * c * 1e-6 * np.cos(k * x)], 1
    )
    pts = mesh._tube(
        jnp.asarray(cen), jnp.asarray(tan / np.linalg.norm(tan, axis=1)[:, None]), a, n_per_ring
    )
    return pts, 2 * np.pi * a / n_per_ring


def test_refined_matches_dense():
    """float32 Cholesky + float64 refinement equals the float64 LU (per-point eps, 6 rhs)."""
    pts, h = _short_helix_tube()
    n = pts.shape[0]
    e = 0.44 * h * jnp.linspace(0.8, 1.2, n)
    rhs = stokes.rigid_modes(pts, jnp.mean(pts, axis=0)) * MU
    x_d = np.asarray(stokes.solve(pts, e, rhs))
    x_r, info = stokes.solve(pts, e, rhs, method="refined", return_info=True)
    rel = np.linalg.norm(np.asarray(x_r) - x_d, axis=0) / np.linalg.norm(x_d, axis=0)
    print(f"N = {n}: refined vs dense {rel.max():.1e}, {info}")
    assert x_r.shape == rhs.shape and rel.max() < 1e-10
    assert info["factorization"] == "cholesky" and info["residual"] <= 1e-12
    assert 1 <= info["iterations"] <= 5
    x1 = stokes.solve(pts, 0.44 * h, rhs[:, 3], method="refined", rtol=1e-13)
    x1d = stokes.solve(pts, 0.44 * h, rhs[:, 3])
    assert x1.shape == (3 * n,)
    assert float(jnp.linalg.norm(x1 - x1d) / jnp.linalg.norm(x1d)) < 1e-10
    with pytest.raises(RuntimeError, match="did not reach rtol = 1e-30.*30 iterations"):
        stokes.solve(pts, e, rhs[:, :1], method="refined", rtol=1e-30)


def test_refined_factorization_in_place_and_lu_fallback():
    """The float32 Cholesky works in the assembled array (no full-size copy); a symmetric
    indefinite matrix falls back to float32 LU with a warning and says so."""
    import tracemalloc

    from jaxflick.stokes._assembly import _factorize32

    rng = np.random.default_rng(0)
    m = 600
    q = rng.standard_normal((m, m))
    spd = (q @ q.T / m + np.eye(m)).astype(np.float32)
    b = rng.standard_normal((m, 2)).astype(np.float32)
    g = spd.copy()
    tracemalloc.start()
    solve32, name, _ = _factorize32(g, lambda out: None)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert name == "cholesky" and peak < 0.25 * g.nbytes
    np.testing.assert_allclose(spd.astype(float) @ solve32(b), b, atol=1e-3)
    ind = spd.copy()
    ind[np.arange(0, m, 7), np.arange(0, m, 7)] -= 50.0  # symmetric, indefinite
    g = ind.copy()
    with pytest.warns(RuntimeWarning, match="Cholesky .* failed.*float32 LU"):
        solve32, name, _ = _factorize32(g, lambda out: np.copyto(out, ind))
    assert name == "lu"
    x = solve32(b).astype(float)
    r = ind.astype(float) @ x - b
    assert np.linalg.norm(r) < 1e-3 * np.linalg.norm(ind.astype(float)) * np.linalg.norm(x)


def test_refined_not_traceable():
    pts, h = _short_helix_tube(5, 20)
    rhs = stokes.rigid_modes(pts, jnp.zeros(3))[:, 0] * MU
    with pytest.raises(TypeError, match="host-side.*cannot be traced"):
        jax.jit(lambda p: stokes.solve(p, 0.44 * h, rhs, method="refined"))(pts)
    with pytest.raises(TypeError, match="host-side.*cannot be traced"):
        stokes.resistance(pts, 0.44 * h, MU, method="refined")


def test_sphere_drag_default_resolution():
    a = 1e-6
    pts, eps = _sphere(stokes.DEFAULT_N_BODY, a)
    r = np.asarray(stokes.resistance(pts, eps, MU))
    ex = np.asarray(stokes.sphere_resistance(a, MU))
    rel = np.diag(r) / np.diag(ex) - 1
    print("sphere (N=800, eps=0.35h) relative errors:", np.round(rel, 4))
    assert np.all(np.abs(rel) < 0.02)
    assert stokes.is_spd(r)
    off = r - np.diag(np.diag(r))
    assert np.abs(off[:3, :3]).max() < 1e-3 * r[0, 0]


def test_spheroid_table1_default_resolution():
    body, fluid = CellBody(), Fluid()
    rc = np.asarray(stokes.spheroid_resistance(body, fluid, "center"))
    np.testing.assert_allclose(
        np.diag(rc), [1.514e-8, 1.825e-8, 1.825e-8, 1.103e-20, 2.947e-20, 2.947e-20], rtol=5e-4
    )  # REFERENCES.md values
    r0 = np.asarray(stokes.body_resistance(body, fluid, cache=False))
    ex0 = np.asarray(stokes.spheroid_resistance(body, fluid))  # about the attachment point
    # compare about the centre (diagonal there) and about the attachment point
    rcen = np.asarray(stokes.shift_resistance(r0, jnp.zeros(3), mesh.body_center(body)))
    rel = np.diag(rcen) / np.diag(rc) - 1
    print("Table I spheroid (N=800) diagonal relative errors about the centre:", np.round(rel, 4))
    assert np.all(np.abs(rel) < 0.02)
    rel0 = np.diag(r0) / np.diag(ex0) - 1
    print("... about the attachment point:", np.round(rel0, 4))
    assert np.all(np.abs(rel0) < 0.02)
    assert stokes.is_spd(r0) and stokes.is_spd(ex0)


def test_sphere_convergence_in_n():
    """Error of the sphere drag at eps = 0.35 h falls like h^p; regression slope measured."""
    a = 1e-6
    ex = np.diag(np.asarray(stokes.sphere_resistance(a, MU)))
    hs, et, er = [], [], []
    for n in (200, 400, 800):
        pts, _, h = mesh.ellipsoid(a, a, n)
        d = np.diag(np.asarray(stokes.resistance(pts, 0.35 * h, MU)))
        hs.append(float(h))
        et.append(abs(d[0] / ex[0] - 1))
        er.append(abs(d[3] / ex[3] - 1))
    pt, pr = convergence_order(hs, et), convergence_order(hs, er)
    print(
        f"sphere convergence in h (eps = 0.35 h): translation order {pt:.2f} errors {et}; "
        f"rotation order {pr:.2f} errors {er}"
    )
    assert 0.5 < pt < 1.5 and 0.5 < pr < 1.5
    assert et[-1] < et[0] and er[-1] < er[0]


def test_sphere_error_against_eps():
    """At fixed N the error changes monotonically with eps/h (regularization vs quadrature)."""
    a = 1e-6
    pts, _, h = mesh.ellipsoid(a, a, 400)
    ex = float(6 * np.pi * MU * a)
    ratios = [0.2, 0.3, 0.4, 0.5]
    errs = [float(stokes.resistance(pts, q * h, MU)[0, 0]) / ex - 1 for q in ratios]
    slope = np.polyfit(ratios, errs, 1)[0]
    print(
        f"sphere N=400 translational error vs eps/h {ratios}: {np.round(errs, 4)}; "
        f"d(error)/d(eps/h) = {slope:.3f}"
    )
    assert np.all(np.diff(errs) > 0)
    assert errs[0] < 0 < errs[-1]  # the default ratio 0.35 sits near the zero crossing


def test_rigid_solves_both_ways():
    pts, eps = _sphere(200)
    r = stokes.resistance(pts, eps, MU)
    u, w = jnp.array([1e-6, -2e-6, 0.5e-6]), jnp.array([3.0, 0.0, -1.0])
    f = stokes.rigid_forces(pts, eps, MU, u, w)
    ft = stokes.rigid_modes(pts, jnp.zeros(3)).T @ f.reshape(-1)
    np.testing.assert_allclose(
        ft, r @ jnp.concatenate([u, w]), rtol=1e-9, atol=1e-9 * float(jnp.abs(ft).max())
    )
    u2, w2 = stokes.rigid_velocities(r, ft[:3], ft[3:])
    np.testing.assert_allclose(u2, u, rtol=1e-8)
    np.testing.assert_allclose(w2, w, rtol=1e-8, atol=1e-8)


def test_shift_resistance_consistent():
    pts, eps = _sphere(100)
    c = jnp.array([0.3e-6, -0.2e-6, 0.1e-6])
    r0 = stokes.resistance(pts, eps, MU)
    rc = stokes.resistance(pts, eps, MU, c)
    np.testing.assert_allclose(
        stokes.shift_resistance(r0, jnp.zeros(3), c),
        rc,
        rtol=1e-8,
        atol=1e-8 * float(jnp.abs(rc).max()),
    )


def test_short_helix_vs_rft_order():
    """Stokeslet tube vs local RFT of the same centreline: A, B, D agree within a factor 2.

    Tolerance: RFT is only leading order in 1/ln(P/r) (and ignores the end effects of a short
    helix), so an order check 0.5 < ratio < 2 is what it can support; Gray-Hancock and
    Lighthill coefficients differ from each other by ~1.5x for this helix.
    """
    f = Flagellum(length=1.5e-6)
    rf = np.asarray(stokes.flagellum_resistance(f, Fluid(), cache=False))
    assert stokes.is_spd(rf)
    for coef in ("gray-hancock", "lighthill"):
        rr = np.asarray(rft.centreline_resistance(f, Fluid(), coef))
        ratios = [
            rf[0, 0] / rr[0, 0],
            rf[0, 3] / rr[0, 3],
            rf[3, 3] / rr[3, 3],
            rf[1, 1] / rr[1, 1],
        ]
        print(f"helix L=1.5um Stokeslet/RFT({coef}) A, B, D, A_perp: {np.round(ratios, 3)}")
        assert all(0.5 < q < 2 for q in ratios)
    assert rf[0, 3] > 0  # spin about +x pushes fluid to +x (pusher)


def test_resistance_gradient_body_axes():
    def r_of(a, b):
        return stokes.body_resistance(
            CellBody(length=2 * a, width=2 * b), Fluid(), n=120, cache=False
        )

    a0, b0 = 1.6e-6, 0.6e-6
    ga = np.asarray(jax.jacfwd(r_of, argnums=0)(jnp.asarray(a0), jnp.asarray(b0)))
    gb = np.asarray(jax.jacfwd(r_of, argnums=1)(jnp.asarray(a0), jnp.asarray(b0)))
    fa = central_difference(lambda a: np.asarray(r_of(a, b0)), a0)
    fb = central_difference(lambda b: np.asarray(r_of(a0, b)), b0)
    for g, fd in ((ga, fa), (gb, fb)):
        for sl in (np.s_[:3, :3], np.s_[:3, 3:], np.s_[3:, 3:]):
            np.testing.assert_allclose(g[sl], fd[sl], rtol=1e-4, atol=1e-5 * np.abs(fd[sl]).max())


@pytest.mark.parametrize("name", ["helix_radius", "pitch"])
@pytest.mark.validation
def test_resistance_gradient_helix(name):
    f0 = Flagellum(length=0.5e-6)
    x0 = float(getattr(f0, name))

    def r_of(x):
        f = Flagellum(length=0.5e-6, **{name: x})
        return stokes.flagellum_resistance(f, Fluid(), n_rings=36, cache=False)

    g = np.asarray(jax.jacfwd(r_of)(jnp.asarray(x0)))
    fd = central_difference(lambda x: np.asarray(r_of(x)), x0)
    for sl in (np.s_[:3, :3], np.s_[:3, 3:], np.s_[3:, 3:]):
        np.testing.assert_allclose(g[sl], fd[sl], rtol=1e-4, atol=1e-5 * np.abs(fd[sl]).max())


def test_cache_roundtrip(tmp_path, monkeypatch):
    monkeypatch.setenv("JAXFLICK_CACHE", str(tmp_path))
    body = CellBody()
    r1 = stokes.body_resistance(body, Fluid(), n=100)
    files = list(tmp_path.glob("body_resistance-*.npz"))
    assert len(files) == 1
    r2 = stokes.body_resistance(body, Fluid(), n=100)
    np.testing.assert_array_equal(r1, r2)
    files[0].write_bytes(b"corrupt")
    r3 = stokes.body_resistance(body, Fluid(), n=100)
    np.testing.assert_allclose(r3, r1, rtol=1e-12)
    stokes.body_resistance(body, Fluid(viscosity=2e-3), n=100)
    assert len(list(tmp_path.glob("body_resistance-*.npz"))) == 2  # new key, new entry


def test_bad_input():
    pts, eps = _sphere(50)
    with pytest.raises(ValueError, match="eps"):
        stokes.assemble(pts, 0.0)
    with pytest.raises(ValueError, match="eps"):
        stokes.resistance(pts, -1e-8, MU)
    bad = pts.at[3, 1].set(jnp.nan)
    with pytest.raises(ValueError, match="non-finite"):
        stokes.resistance(bad, eps, MU)
    with pytest.raises(ValueError, match="shape"):
        stokes.assemble(pts[:, :2], eps)
    with pytest.raises(ValueError, match="viscosity"):
        stokes.resistance(pts, eps, 0.0)
    with pytest.raises(ValueError, match="method = 'lu'.*'dense', 'gmres' or 'refined'"):
        stokes.solve(pts, eps, jnp.zeros(150), method="lu")
    with pytest.raises(ValueError, match="coarser than"):
        stokes.flagellum_resistance(Flagellum(), Fluid(), n_rings=50)


def test_dense_resistance_value_and_forward_derivative():
    """stokes.dense_resistance equals stokes.resistance, and its custom JVP equals a central
    difference along a non-uniform stretch of the cloud and of the viscosity."""
    pts, eps = _sphere(48)
    e = jnp.full((pts.shape[0],), eps)
    r = stokes.dense_resistance(pts, e, MU)
    np.testing.assert_allclose(r, stokes.resistance(pts, e, MU), rtol=1e-10, atol=0)
    stretch = jnp.array([1.3, 0.8, 1.0])

    def f(s):
        return stokes.dense_resistance(
            pts * (1 + s * (stretch - 1)), e * (1 + 0.2 * s), MU * (1 + s)
        )

    _, dr = jax.jvp(f, (0.0,), (1.0,))
    fd = central_difference(f, 0.0)
    np.testing.assert_allclose(dr, fd, rtol=0, atol=1e-6 * float(np.abs(fd).max()))


def test_euler_critical_reference_values():
    f_u, m_u = (float(x) for x in critical_loads(EI_UNWOUND, 100e-9))
    f_d, m_d = (float(x) for x in critical_loads(EI_EULER_SON, 100e-9))
    # REFERENCES.md: EI_u -> 35.5 pN, 2262 pN nm; 1e-26 -> 9.87 pN, 628 pN nm
    np.testing.assert_allclose([f_u * 1e12, m_u * 1e21], [35.5, 2262], rtol=2e-3)
    np.testing.assert_allclose([f_d * 1e12, m_d * 1e21], [9.87, 628], rtol=2e-3)


def test_fig1_mean_lines_and_points():
    fig = fig1_mean({"ours": (1.7e-12, 2.4e-18, {"marker": "o"})}, speed=70e-6)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    solid, dashed, point = ax.lines[:3]
    x, y = solid.get_data()
    np.testing.assert_allclose(y, 1 - x**2, atol=1e-12)  # F/F_cr + (M/M_cr)^2 = 1
    xd, yd = dashed.get_data()
    s = EI_EULER_SON / EI_UNWOUND
    np.testing.assert_allclose(yd / s + (xd / s) ** 2, 1, atol=1e-12)
    assert dashed.get_linestyle() == "--" and solid.get_linestyle() == "-"
    f_cr, m_cr = (float(x) for x in critical_loads(EI_UNWOUND, 100e-9))
    np.testing.assert_allclose(point.get_data(), [[2.4e-18 / m_cr], [1.7e-12 / f_cr]])


def test_loads_cli_bad_speed(capsys):
    assert main(["loads", "--speed", "-3"]) == 2
    assert "speed" in capsys.readouterr().err


@pytest.mark.slow
def test_loads_cli_and_stage(tmp_path, capsys):
    assert main(["loads", "--speed", "70"]) == 0
    text = capsys.readouterr().out
    assert "regularized Stokeslets" in text and "1D model (lighthill)" in text
    from jaxflick.reproduce import hydrodynamics

    res = hydrodynamics.run(tmp_path, quick=True)
    json.dumps(res)
    assert (tmp_path / "fig1_mean.png").exists()
    assert res["F_ratio_to_1D"]["paper"] == 1.3
    print("stage summary:", {k: v for k, v in res.items() if k != "R_flagellum"})


@pytest.mark.validation
def test_sphere_convergence_fine():
    """Longer sphere series (N to 3200) for the convergence order at eps = 0.35 h."""
    from helpers import convergence_order

    from jaxflick import mesh, stokes

    ex = np.diag(np.asarray(stokes.sphere_resistance(1e-6, 1e-3)))
    hs, et, er = [], [], []
    for n in (400, 800, 1600, 3200):
        pts, _, h = mesh.ellipsoid(1e-6, 1e-6, n)
        d = np.diag(np.asarray(stokes.resistance(pts, 0.35 * h, 1e-3)))
        hs.append(float(h))
        et.append(abs(d[0] / ex[0] - 1))
        er.append(abs(d[3] / ex[3] - 1))
    print("h", hs, "translation errors", et, "order", convergence_order(hs, et))
    print("rotation errors", er, "order", convergence_order(hs, er))
    assert convergence_order(hs, et) > 0.5 and convergence_order(hs, er) > 0.5


def _helix_tube(n_per_ring):
    """Surface tube of the study helix (`helpers.study_helix`), rings of `n_per_ring` points
    as far apart as the points on a ring. Returns points, spacing h."""
    n_rings = int(np.ceil(STUDY_LENGTH / (2 * np.pi * STUDY_A / n_per_ring))) + 1
    s = jnp.linspace(0.0, STUDY_LENGTH, n_rings)
    centre = jax.vmap(study_helix)(s)
    tangent = jax.vmap(jax.jacfwd(study_helix))(s)  # unit: s is the arclength
    pts = mesh._tube(centre, tangent, STUDY_A, n_per_ring)
    return pts, max(STUDY_LENGTH / (n_rings - 1), 2 * np.pi * STUDY_A / n_per_ring)


def _axial_coefficients(n_per_ring, ratio, method):
    """(A11, A12, A22) of the tube in units of mu R, mu R^2, mu R^3 (F, T on the fluid)."""
    mu, rh = 1e-3, STUDY_R
    pts, h = _helix_tube(n_per_ring)
    k = stokes.rigid_modes(pts, jnp.array([STUDY_AXIAL / 2, 0.0, 0.0]))[:, jnp.array([0, 3])]
    f = stokes.solve(pts, ratio * h, mu * k, method=method)
    r = np.asarray(k.T @ f)
    return np.array([r[0, 0] / rh, 0.5 * (r[0, 1] + r[1, 0]) / rh**2, r[1, 1] / rh**3]) / mu, h


@pytest.mark.validation
def test_default_flagellum_eps_within_two_percent_of_the_continuum_limit():
    """The flagellar tube's default regularization (eps = FLAGELLUM_EPS_RATIO x spacing, 7
    points per ring): A11, A12, A22 of the study helix within 2% of the continuum limit,
    extrapolated linearly in the spacing h (the error is O(h), benchmarks/results_helix.md)
    from 10 and 12 points per ring solved in the test (mixed-precision "refined" solves).
    Measured +1.1%, -0.6%, +1.7%. The former 0.35 x spacing misses A12, the coefficient that
    sets the thrust, by 3.3%."""
    ratio = stokes.FLAGELLUM_EPS_RATIO
    (c10, h10), (c12, h12) = (_axial_coefficients(m, ratio, "refined") for m in (10, 12))
    limit = c12 + (c12 - c10) * h12 / (h10 - h12)
    default, _ = _axial_coefficients(stokes.DEFAULT_N_PER_RING, ratio, "dense")
    err = default / limit - 1
    print(f"limit A11, A12, A22 = {np.round(limit, 4)}; default errors {np.round(100 * err, 2)}%")
    assert np.all(np.abs(err) < 0.02), err
    former, _ = _axial_coefficients(stokes.DEFAULT_N_PER_RING, 0.35, "dense")
    assert former[1] / limit[1] - 1 < -0.02
