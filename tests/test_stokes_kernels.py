"""Pair kernels: eps -> 0 limits against the singular Stokeslet, rotlet and dipole."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxflick.stokes import cross_matrix, dipole, rotlet, stokeslet


def singular_stokeslet(x):
    r = np.linalg.norm(x)
    return (np.eye(3) / r + np.outer(x, x) / r**3) / (8 * np.pi)


def singular_rotlet(x):
    # mu u = (m x x) / (8 pi r^3)  ->  matrix acting on m: -[x]_x / (8 pi r^3)
    r = np.linalg.norm(x)
    return -np.asarray(cross_matrix(jnp.asarray(x))) / (8 * np.pi * r**3)


def singular_dipole(x):
    # mu w = (1/2) curl of the singular rotlet flow = (-m / r^3 + 3 (m.x) x / r^5) / (16 pi)
    r = np.linalg.norm(x)
    return (-np.eye(3) / r**3 + 3 * np.outer(x, x) / r**5) / (16 * np.pi)


POINTS = [np.array([1.0, 0.3, -0.2]), np.array([-0.1, 2.0, 0.5]), np.array([0.0, 0.0, 0.7])]


@pytest.mark.parametrize(
    "kernel, exact, expected_order",
    [
        (stokeslet, singular_stokeslet, 2),  # H1 = (r^2 + 2e^2)/(r^2+e^2)^1.5: O(e^2)
        (rotlet, singular_rotlet, 4),  # Q: the e^2 terms cancel, O(e^4)
        (dipole, singular_dipole, 4),
    ],
)
def test_eps_to_zero(kernel, exact, expected_order):
    for x in POINTS:
        ref = exact(x)
        errs = []
        epss = [1e-1, 5e-2, 2.5e-2, 1.25e-2]
        for e in epss:
            errs.append(np.max(np.abs(np.asarray(kernel(jnp.asarray(x), e)) - ref)))
        order = np.polyfit(np.log(epss), np.log(errs), 1)[0]
        tiny = np.max(np.abs(np.asarray(kernel(jnp.asarray(x), 1e-7)) - ref)) / np.max(np.abs(ref))
        print(f"{kernel.__name__} at {x}: eps->0 order {order:.2f}, rel error at 1e-7: {tiny:.1e}")
        assert tiny < 1e-12
        assert abs(order - expected_order) < 0.15


def test_rotlet_is_half_curl_of_stokeslet_far_field():
    """(1/2) curl of the Stokeslet flow is the rotlet acting on the force (r >> eps)."""
    g = jnp.array([0.3, -1.0, 0.4])
    eps = 1e-3

    def u(x):
        return stokeslet(x, eps) @ g

    for x in POINTS:
        j = jax.jacfwd(u)(jnp.asarray(x))
        w = 0.5 * jnp.array([j[2, 1] - j[1, 2], j[0, 2] - j[2, 0], j[1, 0] - j[0, 1]])
        np.testing.assert_allclose(w, rotlet(jnp.asarray(x), eps) @ g, rtol=1e-5)


def test_kernels_finite_at_coincident_points():
    z = jnp.zeros(3)
    for k in (stokeslet, rotlet, dipole):
        v = k(z, 0.1)
        assert np.all(np.isfinite(v))
        gr = jax.jacfwd(lambda x, k=k: k(x, 0.1))(z)
        assert np.all(np.isfinite(gr))
    np.testing.assert_allclose(stokeslet(z, 0.1), np.eye(3) * 2 / (8 * np.pi * 0.1), rtol=1e-14)
