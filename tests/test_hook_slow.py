"""Long hook validation (run with `python -m pytest -m slow tests/test_hook_slow.py`)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference, convergence_order

from jaxflick import hook


@pytest.mark.slow
def test_exact_grid_high_resolution():
    """n_steps = 8192: ODE vs exact to 1e-12 on a 20 x 11 grid, k_h in [0.1, 2], m in [0, 0.5]."""
    K, M = np.meshgrid(np.linspace(0.1, 2.0, 20), np.linspace(0.0, 0.5, 11), indexing="ij")
    d = hook.solve(K, M, n_steps=8192, n_save=2).d3[..., -1, :]
    e = hook.exact_end_direction(K, jnp.stack([0 * M, M], -1))
    err = float(jnp.max(jnp.abs(d - e)))
    print("max error at n_steps = 8192:", err)
    assert err < 1e-12


@pytest.mark.validation
def test_rk4_order_of_the_phi_limit():
    """The forward sensitivity (phi at m = 0) also converges at order 4 +- 0.15."""
    k = 0.2
    ns = [16, 32, 64, 128]
    errs = [abs(float(hook.end_angles(k, 0.0, n_steps=n)[1]) - 1 / (2 * k)) for n in ns]
    # phi(0) = 1/(2k) is exact here only up to the sensitivity's own RK4 error
    order = convergence_order([1 / n for n in ns], errs)
    print("phi(0) errors", errs, "order", order)
    assert abs(order - 4.0) < 0.15


@pytest.mark.slow
def test_tsit5_gradient_vs_central_differences():
    """Reverse-mode gradient through adaptive Tsit5 vs central differences: rel 1e-5."""
    kw = dict(force=(0.3, 0.0, 0.2), gamma=0.8, solver="tsit5", rtol=1e-12, atol=1e-14)
    g = jax.grad(lambda k: hook.end_angles(k, 0.3, **kw)[0])(0.6)
    fd = central_difference(lambda k: float(hook.end_angles(k, 0.3, **kw)[0]), 0.6)
    assert abs(float(g) - fd) < 1e-5 * abs(fd)
