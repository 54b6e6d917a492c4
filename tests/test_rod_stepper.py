"""The rod's linearly implicit stepper (jaxflick.rod.ros2_solve): second order with lagged
auxiliary matrices."""

import jax
import jax.numpy as jnp
import numpy as np

import jaxflick  # noqa: F401  (float64)
from jaxflick import rod as R


def test_ros2_with_lagged_aux_is_second_order():
    """`ros2_solve` with `aux` (state-dependent data of f evaluated at the stage point and
    reused at the next step) on y' = -a(y) y, a(y) = 1 + y^2 (closed form: y^2 = c e^{-2t} /
    (1 - c e^{-2t}), c = y0^2 / (1 + y0^2)) with fixed steps: errors fall 4x per halving
    (fitted order within 0.3 of 2), as without the lag."""

    def exact(t, y0=1.0):
        c = y0**2 / (1 + y0**2) * np.exp(-2 * t)
        return np.sqrt(c / (1 - c))

    @jax.jit
    def solve(h):
        return run(h, True), run(h, False)

    def run(h, lagged):
        ts = jnp.asarray([1.0])
        kw = dict(rtol=1e3, atol=1e3, dt0=h, dt_max=h, max_steps=10_000)
        if lagged:
            ys, _ = R.ros2_solve(
                lambda t, y, a: -a * y,
                0.0,
                jnp.array([1.0]),
                ts,
                aux=lambda y: 1.0 + y**2,
                derivs=lambda t, y, a: (-a * y, 0.0 * y, jnp.diag(-a)),
                **kw,
            )
        else:
            ys, _ = R.ros2_solve(lambda t, y: -(1 + y**2) * y, 0.0, jnp.array([1.0]), ts, **kw)
        return ys[-1, 0]

    hs = np.array([0.1, 0.05, 0.025])
    out = np.array([solve(jnp.asarray(h)) for h in hs])  # (3, 2): lagged, not lagged
    for j, name in enumerate(("lagged", "exact")):
        errs = np.abs(out[:, j] - exact(1.0))
        order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
        print(name, errs, "order", order)
        assert abs(order - 2.0) < 0.3
