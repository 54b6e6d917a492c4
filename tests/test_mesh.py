"""Meshes: tapered helix (extent, arclength, handedness), tube, ellipsoid uniformity."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference

from jaxflick import Flagellum, mesh, rft
from jaxflick.params import Fluid


def test_axial_extent_table1():
    s = float(mesh.helix_axial_extent(Flagellum()))
    print(f"axial extent {s * 1e6:.4f} um (REFERENCES.md: about 3.97 um)")
    assert abs(s - 3.97e-6) < 0.01e-6


def test_centreline_arclength_and_endpoints():
    f = Flagellum()
    p, t, s = mesh.helix_centreline(f, 4001)
    seg = np.linalg.norm(np.diff(np.asarray(p), axis=0), axis=1)
    # uniform in arclength: chords all equal to ds up to curvature O(ds^2)
    ds = float(f.length) / 4000
    assert np.max(np.abs(seg / ds - 1)) < 1e-5
    assert abs(seg.sum() - float(f.length)) / float(f.length) < 1e-6
    np.testing.assert_allclose(p[0], 0.0, atol=1e-20)
    np.testing.assert_allclose(t[0], [1.0, 0.0, 0.0], atol=1e-12)  # leaves the body normally
    assert abs(float(p[-1, 0]) - float(mesh.helix_axial_extent(f))) < 1e-15
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1.0, atol=1e-12)
    # tangents match finite differences of the points
    fd = (p[2:] - p[:-2]) / (2 * ds)
    assert np.max(np.abs(fd - t[1:-1])) < 3e-5  # O(ds^2 p'''), largest in the taper


def test_left_handed():
    """Torsion of a left-handed helix is negative: (r' x r'') . r''' < 0 far from the taper."""
    p, _, _ = mesh.helix_centreline(Flagellum(), 2001)
    p = np.asarray(p)[1000:1100]
    d1, d2, d3 = (np.diff(p, k, axis=0)[: len(p) - 3] for k in (1, 2, 3))
    tors = np.einsum("ij,ij->i", np.cross(d1, d2), d3)
    assert mesh.HANDEDNESS == -1 and np.all(tors < 0)
    q, _, _ = mesh.helix_centreline(Flagellum(), 2001, handedness=1)
    q = np.asarray(q)[1000:1100]
    e1, e2, e3 = (np.diff(q, k, axis=0)[: len(q) - 3] for k in (1, 2, 3))
    assert np.all(np.einsum("ij,ij->i", np.cross(e1, e2), e3) > 0)


def test_handedness_pushes_with_rft():
    """Spin about +x (hook torque of M_M < 0) pushes fluid to +x: thrust on the cell toward -x."""
    r = np.asarray(rft.centreline_resistance(Flagellum(), Fluid()))
    # force on the fluid for Omega = e_x, U = 0: along +x, so the fluid pushes the helix to -x
    assert r[0, 3] > 0
    # free helix+body force balance (1D): U_x = -R[0,3] / (R[0,0] + zeta) < 0 -> toward body
    assert -r[0, 3] / r[0, 0] < 0


@pytest.mark.parametrize("name", ["length", "pitch", "helix_radius", "taper"])
def test_axial_extent_gradient(name):
    f0 = Flagellum()
    x0 = float(getattr(f0, name))

    def s_of(x):
        return mesh.helix_axial_extent(Flagellum(**{name: x}))

    g = float(jax.grad(s_of)(jnp.asarray(x0)))
    fd = float(central_difference(lambda x: float(s_of(x)), x0))
    assert abs(g - fd) <= 1e-6 * abs(fd) + 1e-12


def test_centreline_gradient():
    def last_point(R):
        return mesh.helix_centreline(Flagellum(helix_radius=R), 50)[0][17]

    jac = np.asarray(jax.jacfwd(last_point)(jnp.asarray(0.14e-6)))
    fd = central_difference(lambda R: np.asarray(last_point(R)), 0.14e-6)
    np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-9 * np.abs(fd).max())


def test_tube_geometry():
    f = Flagellum()
    n_rings, n_per = 330, 7
    pts, w, h = mesh.helix_tube(f, n_rings, n_per)
    c, t, _ = mesh.helix_centreline(f, n_rings)
    p = np.asarray(pts).reshape(n_rings, n_per, 3)
    rad = p - np.asarray(c)[:, None, :]
    np.testing.assert_allclose(np.linalg.norm(rad, axis=-1), float(f.filament_radius), rtol=1e-12)
    np.testing.assert_allclose(np.einsum("rpi,ri->rp", rad, np.asarray(t)), 0.0, atol=1e-20)
    area = 2 * np.pi * float(f.filament_radius) * float(f.length)
    assert abs(float(np.sum(w)) - area) / area < 1e-12
    assert float(h) <= float(f.filament_radius)


def test_tube_too_coarse():
    with pytest.raises(ValueError, match="coarser than"):
        mesh.helix_tube(Flagellum(), 100, 7)
    with pytest.raises(ValueError, match="coarser than"):
        mesh.helix_tube(Flagellum(), 400, 5)


def test_ellipsoid_area_and_uniformity():
    a, b = 1.6e-6, 0.6e-6
    e = np.sqrt(1 - b**2 / a**2)
    exact = 2 * np.pi * b**2 * (1 + a / (b * e) * np.arcsin(e))
    assert abs(float(mesh.ellipsoid_area(a, b)) - exact) / exact < 1e-12
    for n in (200, 800):
        pts, w, h = mesh.ellipsoid(a, b, n)
        p = np.asarray(pts)
        np.testing.assert_allclose(
            (p[:, 0] / a) ** 2 + (p[:, 1] ** 2 + p[:, 2] ** 2) / b**2, 1, atol=1e-12
        )
        d = mesh.nearest_neighbour_distances(p)
        cv = d.std() / d.mean()
        print(
            f"ellipsoid n={n}: nearest-neighbour d/h min {d.min() / h:.3f} max "
            f"{d.max() / h:.3f}, coefficient of variation {cv:.3f}"
        )
        assert cv < 0.06 and d.min() / h > 0.7 and d.max() / h < 1.3
        assert abs(float(np.sum(w)) - exact) / exact < 1e-12
    c = mesh.body_center(mesh_body := __import__("jaxflick").CellBody(), 0.1e-6)
    np.testing.assert_allclose(c, [-float(mesh_body.a) - 0.1e-6, 0, 0])


def test_ellipsoid_gradient():
    def x5(a):
        return mesh.ellipsoid(a, 0.6e-6, 60)[0][5]

    jac = np.asarray(jax.jacfwd(x5)(jnp.asarray(1.6e-6)))
    fd = central_difference(lambda a: np.asarray(x5(a)), 1.6e-6)
    np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-7)


def test_bad_input():
    with pytest.raises(ValueError, match="n = 1"):
        mesh.helix_centreline(Flagellum(), 1)
    with pytest.raises(ValueError, match="handedness"):
        mesh.helix_centreline(Flagellum(), 10, handedness=2)
    with pytest.raises(ValueError, match="exceeds"):
        mesh.ellipsoid(0.5e-6, 0.6e-6, 100)
    with pytest.raises(ValueError, match="a = "):
        mesh.ellipsoid(float("nan"), 0.6e-6, 100)
    with pytest.raises(ValueError, match="n >= 12"):
        mesh.ellipsoid(1e-6, 1e-6, 5)
