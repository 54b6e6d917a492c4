"""L-BFGS (optax) inside a `while_loop`, the fit's objective and its Hessian, one jit each."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import optax

from ._likelihood import _nlp, _Problem


def _OPT():
    # L-BFGS with optax's default zoom (strong Wolfe) line search. A backtracking (Armijo)
    # search compiles ~2x faster but stalls at round-off before |grad| < tol on some
    # bootstrap resamples, so the zoom search is kept.
    return optax.lbfgs()


def _lbfgs(fun, x0, max_steps, tol):
    """Minimize `fun` from `x0` with optax L-BFGS (zoom line search) inside a while_loop."""
    opt = _OPT()
    vg = optax.value_and_grad_from_state(fun)

    def step(carry):
        x, state = carry
        value, grad = vg(x, state=state)
        updates, state = opt.update(grad, state, x, value=value, grad=grad, value_fn=fun)
        return optax.apply_updates(x, updates), state

    def cond(carry):
        _, state = carry
        count = optax.tree.get(state, "count")
        grad = optax.tree.get(state, "grad")
        return (count == 0) | ((count < max_steps) & (optax.tree.norm(grad) >= tol))

    x, state = jax.lax.while_loop(cond, step, (x0, opt.init(x0)))
    value, grad = jax.value_and_grad(fun)(x)
    return x, value, jnp.linalg.norm(grad), optax.tree.get(state, "count")


def _objective(pb: _Problem, weights, drop_prior=None):
    """theta -> objective. With `gradient="forward"` its reverse-mode derivative is computed
    by forward mode (`jax.jacfwd`, p tangents: cheap for the few fit parameters), so the fit
    works with a k_H* that supports forward-mode differentiation only (e.g. implicit
    derivatives through a root find whose loop cannot be reverse-differentiated)."""

    def nlp(th):
        return _nlp(th, pb, weights, drop_prior)

    if pb.gradient == "reverse":
        return nlp

    @jax.custom_vjp
    def f(th):
        return nlp(th)

    def fwd(th):
        return nlp(th), jax.jacfwd(nlp)(th)

    def bwd(g, ct):
        return (ct * g,)

    f.defvjp(fwd, bwd)
    return f


@eqx.filter_jit
def _solve(theta0, pb, weights, max_steps, tol):
    """One fit (weights (n,)) or a vmapped batch of fits (weights (B, n)), one compilation."""

    def one(w):
        return _lbfgs(_objective(pb, w), theta0, max_steps, tol)

    return one(weights) if weights.ndim == 1 else jax.vmap(one)(weights)


@eqx.filter_jit
def _hessian(theta, pb, weights):
    if pb.gradient == "forward":  # forward over forward: for a k_H* with forward-mode only
        return jax.jacfwd(jax.jacfwd(_nlp))(theta, pb, weights)
    return jax.hessian(_nlp)(theta, pb, weights)


@eqx.filter_jit
def _profile_values(theta_hat, pb, grid, index, max_steps, tol):
    """(G,) minimum over the other parameters of the objective without the prior of
    stiffness `index` (traced: one compilation for every stiffness), with theta[index] fixed
    at every value of `grid` (G,), vmapped. The fixed entry gets no gradient, so the
    optimizer leaves it where it is set."""
    weights = jnp.ones(pb.data.torque.shape[0])
    fun = _objective(pb, weights, drop_prior=index)

    def one(v):
        def f(th):
            return fun(th.at[index].set(v))

        x, value, gnorm, _ = _lbfgs(f, theta_hat.at[index].set(v), max_steps, tol)
        return value, gnorm

    return jax.vmap(one)(grid)
