"""Gradient-based fitting of hook stiffness to observed runs (optax), with uncertainty.

The question (paper §I.A and §III.C): which hook bending stiffness EI makes a stability
criterion explain the observed labels, i.e. that every pre-flick run was unstable (a flick
followed) and every post-flick run stable? Two criteria are available:

- **dynamic** (this paper): run i is unstable when k_H < k_H*, with k_H = EI / (M_i L_H)
  (§II.B) and k_H* the critical stiffness of its own body geometry (§III.A, Fig 5). The
  *margin* is m_i = log(k_H*_i / k_H,i) = log(M_i L_H k_H*_i / EI) (> 0: unstable).
- **euler** (static Euler/Greenhill buckling, Son et al. 2013, the criterion that led them to
  EI ~ 1e-26 N m^2): c_i = F_i/F_cr + (M_i/M_cr)^2 with F_cr = pi^2 EI/L_H^2,
  M_cr = 2 pi EI/L_H (Fig 1); margin m_i = log c_i, from `jaxflick.hook.euler_criterion` (or any
  callable `(force, torque, EI, length) -> c` passed as `criterion`).

**Likelihood.** P(unstable_i) = sigmoid(beta m_i): a logistic in the margin with sharpness
beta (1/beta ~ the relative error of the loads). Both margins are logarithmic, so beta has
the same meaning for both criteria. Stiffness models: ``"two"`` (EI_u for pre-flick runs,
EI_w for post-flick runs, both free) or ``"single"`` (one EI for every run). Parameters are
fitted in log space: log(EI / 1e-25 N m^2), log(beta).

**The prior, and why there is one (documented, weak).** With labels that are perfectly
separated by the criterion the maximum-likelihood sharpness diverges (beta -> inf). Worse, in
the two-stiffness model with the usual labels (all pre-flick unstable, all post-flick stable)
each stiffness only sees runs of one label, so the data give *one-sided bounds only*:
EI_u < min_i(threshold of pre-flick run i) and EI_w > max_j(threshold of post-flick run j),
and the likelihood is maximal at EI_u -> 0, EI_w -> inf. The fit therefore maximizes the
posterior with an explicit weak prior (`Prior`): log10 EI ~ Normal(-25, 1) (the paper's
order of magnitude "EI ~ 1e-25 N m^2", §I, one decade wide, deliberately not the measured
EI_u/EI_w), and log beta ~ Normal(log 5, 1) (5 = 1/20 %, the paper's 15-20 % model error,
§III.C). Alternatively pass a fixed `sharpness`. `StiffnessFit` also reports the per-run
threshold stiffnesses and the interval of EI consistent with every label, which is the
data's actual information; when a value is prior-dominated (`label_bound` says which side
is open) the fit says so instead of presenting it as a measurement.

**Uncertainty.** Laplace approximation: covariance = inverse of `jax.hessian` of the negative
log posterior at the optimum (in the log parameters), and/or a stratified bootstrap over runs
(runs resampled within each phase, every refit in one vmapped, single-compilation call).

**Gradients.** `kh_star` may be an array (k_H* depends on body geometry only, the paper's
case) or a differentiable callable `kh_star(ei_run, extra) -> (n,)` of the per-run stiffness
and of extra fitted parameters `extra`, e.g. `jaxflick.stability.critical_kh_batch` with its
implicit (optimistix) derivative; gradients flow through it, never by finite differences.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.flatten_util import ravel_pytree

from ._validate import check_finite, check_range, check_shape, is_concrete

__all__ = [
    "EI_SCALE",
    "FitData",
    "Prior",
    "StiffnessFit",
    "fit_stiffness",
    "margins",
    "negative_log_posterior",
    "threshold_stiffness",
]

EI_SCALE = 1e-25  # N m^2: the fit works with log(EI / EI_SCALE) = O(1)
_LN10 = math.log(10.0)


class FitData(eqx.Module):
    """Per-run hook loads and labels for a stiffness fit (n runs, SI units).

    **Fields:**
    - `torque`: (n,) axial hook torque M_x = motor torque, N m (> 0).
    - `force`: (n,) axial compressive hook force F_x, N (>= 0).
    - `unstable`: (n,) float labels, 1.0 where the run was unstable (flick-triggering), else 0.
    - `pre_flick`: (n,) bool, which stiffness applies in the two-stiffness model (EI_u if True).
    - `hook_length`: scalar L_H, m.
    - `synthetic`: True when the loads come from the synthetic run table (static).
    """

    torque: jnp.ndarray = eqx.field(converter=jnp.asarray)
    force: jnp.ndarray = eqx.field(converter=jnp.asarray)
    unstable: jnp.ndarray = eqx.field(converter=lambda x: jnp.asarray(x, dtype=float))
    pre_flick: jnp.ndarray = eqx.field(converter=lambda x: jnp.asarray(x, dtype=bool))
    hook_length: jnp.ndarray = eqx.field(converter=jnp.asarray, default=100e-9)
    synthetic: bool = eqx.field(static=True, default=False)

    def __check_init__(self):
        n = np.shape(self.torque)[0] if np.ndim(self.torque) == 1 else None
        check_shape("FitData.torque", self.torque, (None,))
        for name in ("force", "unstable", "pre_flick"):
            check_shape(f"FitData.{name}", getattr(self, name), (n,))
        check_range("FitData.torque", self.torque, low=0.0, high=1e-15, unit="N m")
        check_range("FitData.force", self.force, low=0.0, high=1e-6, low_inclusive=True, unit="N")
        check_range("FitData.hook_length", self.hook_length, low=0.0, high=1e-3, unit="m")
        if is_concrete(self.unstable):
            u = np.asarray(self.unstable)
            if not np.all((u == 0.0) | (u == 1.0)):
                raise ValueError("FitData.unstable must contain only 0.0 and 1.0 labels")

    @property
    def n(self) -> int:
        """Number of runs."""
        return int(np.shape(self.torque)[0])

    @classmethod
    def from_runs(cls, runs, torque, force, *, hook_length=100e-9, unstable=None) -> FitData:
        """Fit data for a `jaxflick.runs.Runs` table and its per-run loads.

        **Arguments:** `runs`; `torque`, `force`: (n,) hook loads (N m, N); `hook_length` (m);
        `unstable`: labels (default: pre-flick runs unstable, post-flick runs stable).
        """
        pre = np.asarray(runs.pre_flick)
        return cls(
            torque=torque,
            force=force,
            unstable=pre.astype(float) if unstable is None else unstable,
            pre_flick=pre,
            hook_length=hook_length,
            synthetic=bool(runs.synthetic),
        )


class Prior(eqx.Module):
    """Weak Gaussian prior of the fit (see module docstring for why it exists).

    `log10_ei_mean`, `log10_ei_sd`: prior on log10(EI / N m^2) of every fitted stiffness;
    `log_sharpness_mean`, `log_sharpness_sd`: prior on the natural log of the sharpness beta;
    `extra_sd`: sd of a Gaussian prior on the extra parameters about their initial values
    (None: none).
    """

    # array leaves (traced): a new prior never recompiles the fit
    log10_ei_mean: jnp.ndarray = eqx.field(default=-25.0, converter=jnp.asarray)
    log10_ei_sd: jnp.ndarray = eqx.field(default=1.0, converter=jnp.asarray)
    log_sharpness_mean: jnp.ndarray = eqx.field(default=math.log(5.0), converter=jnp.asarray)
    log_sharpness_sd: jnp.ndarray = eqx.field(default=1.0, converter=jnp.asarray)
    extra_sd: jnp.ndarray | None = eqx.field(
        default=None, converter=lambda x: None if x is None else jnp.asarray(x)
    )

    def __check_init__(self):
        check_range("Prior.log10_ei_sd", self.log10_ei_sd, low=0.0)
        check_range("Prior.log_sharpness_sd", self.log_sharpness_sd, low=0.0)
        check_finite("Prior.log10_ei_mean", self.log10_ei_mean)
        check_finite("Prior.log_sharpness_mean", self.log_sharpness_mean)
        if self.extra_sd is not None:
            check_range("Prior.extra_sd", self.extra_sd, low=0.0)


class _Problem(eqx.Module):
    """One fit problem: data, k_H* (array or callable), options. Array leaves are traced; the
    options (strings, floats, callables) are static, so a new data set never retraces."""

    data: FitData
    kh_star: jnp.ndarray | Callable | None
    extra0: jnp.ndarray | None
    criterion: str | Callable = eqx.field(static=True)
    two: bool = eqx.field(static=True)
    fixed_sharpness: float | None = eqx.field(static=True)
    unravel_extra: Callable | None = eqx.field(static=True)
    prior: Prior
    gradient: str = eqx.field(static=True, default="reverse")

    @property
    def n_ei(self) -> int:
        return 2 if self.two else 1

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the entries of theta."""
        out = ("EI_u", "EI_w") if self.two else ("EI",)
        if self.fixed_sharpness is None:
            out += ("sharpness",)
        n_extra = 0 if self.extra0 is None else int(self.extra0.size)
        return out + tuple(f"extra[{i}]" for i in range(n_extra))


def _criterion_fn(criterion):
    if callable(criterion):
        return criterion
    from . import hook  # the hook engineer's Euler/Greenhill criterion

    return hook.euler_criterion


def _unpack(theta, pb: _Problem):
    k = pb.n_ei
    log_ei = theta[:k]
    if pb.fixed_sharpness is None:
        log_beta = theta[k]
        k += 1
    else:
        log_beta = jnp.log(jnp.asarray(pb.fixed_sharpness, dtype=theta.dtype))
    extra = pb.unravel_extra(theta[k:]) if pb.extra0 is not None else None
    return log_ei, log_beta, extra, theta[k:]


def _run_margins(log_ei_run, extra, pb: _Problem):
    """Margins (n,) for per-run log(EI/EI_SCALE) `log_ei_run` (n,)."""
    data = pb.data
    ei_run = EI_SCALE * jnp.exp(log_ei_run)
    if pb.criterion == "dynamic":
        ks = pb.kh_star(ei_run, extra) if callable(pb.kh_star) else pb.kh_star
        # log(k_H*/k_H) with k_H = EI/(M L_H), written in logs so every term is O(1)
        return jnp.log(data.torque * data.hook_length / EI_SCALE) - log_ei_run + jnp.log(ks)
    c = _criterion_fn(pb.criterion)(data.force, data.torque, ei_run, data.hook_length)
    return jnp.log(c)


def _margins(theta, pb: _Problem):
    log_ei, _, extra, _ = _unpack(theta, pb)
    if pb.two:
        log_ei_run = jnp.where(pb.data.pre_flick, log_ei[0], log_ei[1])
    else:
        log_ei_run = jnp.broadcast_to(log_ei[0], pb.data.torque.shape)
    return _run_margins(log_ei_run, extra, pb)


def _nlp(theta, pb: _Problem, weights):
    log_ei, log_beta, _, extra_flat = _unpack(theta, pb)
    logit = jnp.exp(log_beta) * _margins(theta, pb)
    y = pb.data.unstable
    ll = y * jax.nn.log_sigmoid(logit) + (1 - y) * jax.nn.log_sigmoid(-logit)
    p = pb.prior
    log10_ei = (log_ei + math.log(EI_SCALE)) / _LN10
    out = -jnp.sum(weights * ll)
    out = out + 0.5 * jnp.sum(((log10_ei - p.log10_ei_mean) / p.log10_ei_sd) ** 2)
    if pb.fixed_sharpness is None:
        out = out + 0.5 * ((log_beta - p.log_sharpness_mean) / p.log_sharpness_sd) ** 2
    if pb.extra0 is not None and p.extra_sd is not None:
        out = out + 0.5 * jnp.sum(((extra_flat - pb.extra0) / p.extra_sd) ** 2)
    return out


def _OPT():
    # L-BFGS with optax's default zoom (strong Wolfe) line search. A backtracking (Armijo)
    # search compiles ~2x faster but stalls at round-off before |grad| < tol on some
    # bootstrap resamples (measured: 7 of 40 hit max_steps), so the zoom search is kept.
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


@eqx.filter_jit
def _solve(theta0, pb, weights, max_steps, tol):
    """One fit (weights (n,)) or a vmapped batch of fits (weights (B, n)), one compilation."""

    def one(w):
        return _lbfgs(_objective(pb, w), theta0, max_steps, tol)

    return one(weights) if weights.ndim == 1 else jax.vmap(one)(weights)


@eqx.filter_jit
def _nlp_jit(theta, pb, weights):
    return _nlp(theta, pb, weights)


@eqx.filter_jit
def _margins_jit(theta, pb):
    return _margins(theta, pb)


@eqx.filter_jit
def _hessian(theta, pb, weights):
    if pb.gradient == "forward":  # forward over forward: for a k_H* with forward-mode only
        return jax.jacfwd(jax.jacfwd(_nlp))(theta, pb, weights)
    return jax.hessian(_nlp)(theta, pb, weights)


def _objective(pb: _Problem, weights):
    """theta -> objective. With `gradient="forward"` its reverse-mode derivative is computed
    by forward mode (`jax.jacfwd`, p tangents: cheap for the few fit parameters), so the fit
    works with a k_H* that supports forward-mode differentiation only (e.g. implicit
    derivatives through a root find whose loop cannot be reverse-differentiated)."""
    if pb.gradient == "reverse":
        return lambda th: _nlp(th, pb, weights)

    @jax.custom_vjp
    def f(th):
        return _nlp(th, pb, weights)

    def fwd(th):
        return _nlp(th, pb, weights), jax.jacfwd(lambda t: _nlp(t, pb, weights))(th)

    def bwd(g, ct):
        return (ct * g,)

    f.defvjp(fwd, bwd)
    return f


def _problem(
    data, criterion, kh_star, stiffness, sharpness, prior, extra_init, gradient="reverse"
) -> _Problem:
    """Validate the options at the Python boundary and build the problem."""
    if gradient not in ("reverse", "forward"):
        raise ValueError(f"gradient = {gradient!r} is invalid: use 'reverse' or 'forward'")
    if not isinstance(data, FitData):
        raise ValueError(f"data must be a FitData, got {type(data).__name__}")
    if not (criterion in ("dynamic", "euler") or callable(criterion)):
        raise ValueError(
            f"criterion = {criterion!r} is invalid: use 'dynamic', 'euler' or a callable "
            "(force, torque, EI, length) -> F/F_cr + (M/M_cr)^2"
        )
    if stiffness not in ("two", "single"):
        raise ValueError(f"stiffness = {stiffness!r} is invalid: use 'two' or 'single'")
    if sharpness is not None:
        check_range("sharpness", sharpness, low=0.0)
        sharpness = float(sharpness)
    if criterion == "dynamic":
        if kh_star is None:
            raise ValueError("kh_star is required for criterion='dynamic' (array (n,) or callable)")
        if not callable(kh_star):
            check_shape("kh_star", kh_star, (data.n,))
            check_range("kh_star", kh_star, low=0.0, high=1e3)
            kh_star = jnp.asarray(kh_star, dtype=float)
    else:
        if extra_init is not None:
            raise ValueError(
                "extra_init is only used with criterion='dynamic' and callable kh_star"
            )
        kh_star = None
    prior = Prior() if prior is None else prior
    if not isinstance(prior, Prior):
        raise ValueError(f"prior must be a Prior, got {type(prior).__name__}")
    extra0 = unravel = None
    if extra_init is not None:
        if not callable(kh_star):
            raise ValueError("extra_init needs a callable kh_star(ei_run, extra)")
        extra0, unravel = ravel_pytree(extra_init)
        extra0 = jnp.asarray(extra0, dtype=float)
    # `synthetic` only labels reports: drop it so that it does not enter the jit cache key
    data = dataclasses.replace(data, synthetic=False)
    return _Problem(
        data=data,
        kh_star=kh_star,
        extra0=extra0,
        criterion=criterion if callable(criterion) else str(criterion),
        two=stiffness == "two",
        fixed_sharpness=sharpness,
        unravel_extra=unravel,
        prior=prior,
        gradient=gradient,
    )


def _theta0(pb: _Problem):
    parts = [jnp.zeros(pb.n_ei)]
    if pb.fixed_sharpness is None:
        parts.append(jnp.reshape(pb.prior.log_sharpness_mean, (1,)).astype(float))
    if pb.extra0 is not None:
        parts.append(pb.extra0)
    return jnp.concatenate(parts)


def negative_log_posterior(
    theta,
    data: FitData,
    *,
    criterion="dynamic",
    kh_star=None,
    stiffness="two",
    sharpness=None,
    prior=None,
    extra_init=None,
    weights=None,
):
    """The fit's objective: negative log likelihood of the labels plus the weak prior.

    **Arguments:** `theta`: (p,) unconstrained parameters [log(EI/1e-25) (two for "two":
    EI_u, EI_w; one for "single"), log(beta) (absent when `sharpness` is fixed), the raveled
    extra parameters]; the others as for `fit_stiffness`; `weights`: (n,) run weights
    (default ones; a bootstrap uses resampling counts).

    **Returns:** scalar. Differentiable in `theta` (through `kh_star` too, when callable).
    """
    pb = _problem(data, criterion, kh_star, stiffness, sharpness, prior, extra_init)
    w = jnp.ones(data.n) if weights is None else jnp.asarray(weights, dtype=float)
    return _nlp_jit(jnp.asarray(theta, dtype=float), pb, w)


def margins(
    theta,
    data: FitData,
    *,
    criterion="dynamic",
    kh_star=None,
    stiffness="two",
    sharpness=None,
    extra_init=None,
):
    """Per-run margins m_i at `theta` (> 0: the criterion calls run i unstable), shape (n,).

    Dynamic: m_i = log(k_H*_i / k_H,i); Euler: m_i = log(F_i/F_cr + (M_i/M_cr)^2).
    """
    pb = _problem(data, criterion, kh_star, stiffness, sharpness, None, extra_init)
    return _margins_jit(jnp.asarray(theta, dtype=float), pb)


# Bisection bracket for threshold stiffnesses, N m^2 (the hook's EI is ~1e-26..1e-24).
_EI_BRACKET = (1e-32, 1e-18)


@eqx.filter_jit
def _thresholds(theta, pb):
    _, _, extra, _ = _unpack(theta, pb)
    n = pb.data.torque.shape[0]
    lo = jnp.full(n, math.log(_EI_BRACKET[0] / EI_SCALE))
    hi = jnp.full(n, math.log(_EI_BRACKET[1] / EI_SCALE))
    m_lo = _run_margins(lo, extra, pb)
    m_hi = _run_margins(hi, extra, pb)
    # the margin decreases with EI: positive (unstable) below the threshold
    bracketed = (m_lo > 0) & (m_hi < 0)

    def body(_, lohi):
        a, b = lohi
        mid = 0.5 * (a + b)
        pos = _run_margins(mid, extra, pb) > 0
        return jnp.where(pos, mid, a), jnp.where(pos, b, mid)

    # 60 halvings of the 32-e-fold bracket: log-width 32 / 2^60 ~ 3e-17, below float64 eps
    a, b = jax.lax.fori_loop(0, 60, body, (lo, hi))
    out = EI_SCALE * jnp.exp(0.5 * (a + b))
    return eqx.error_if(
        out,
        ~bracketed,
        "threshold stiffness outside the bisection bracket "
        "1e-32..1e-18 N m^2 (or the margin is not decreasing in EI)",
    )


def threshold_stiffness(
    theta,
    data: FitData,
    *,
    criterion="dynamic",
    kh_star=None,
    stiffness="two",
    sharpness=None,
    extra_init=None,
):
    """Per-run threshold stiffness EI*_i, (n,) in N m^2: run i is unstable iff EI < EI*_i.

    Dynamic: EI*_i = M_i L_H k_H*_i (found by bisection on the margin, so it also holds for a
    k_H* that depends on EI); Euler: the root of F_i/F_cr(EI) + (M_i/M_cr(EI))^2 = 1. `theta`
    supplies the extra parameters of a callable `kh_star` (ignored otherwise).
    """
    pb = _problem(data, criterion, kh_star, stiffness, sharpness, None, extra_init)
    return _thresholds(jnp.asarray(theta, dtype=float), pb)


# Measured stiffnesses (Son et al. 2013, via paper §I) for comparison in reports only.
def _measured():
    from .params import EI_UNWOUND, EI_UNWOUND_SD, EI_WOUND, EI_WOUND_SD

    return {"EI_u": (EI_UNWOUND, EI_UNWOUND_SD), "EI_w": (EI_WOUND, EI_WOUND_SD)}


class StiffnessFit(eqx.Module):
    """Result of `fit_stiffness`: fitted values, Laplace and bootstrap uncertainty, diagnostics.

    **Fields** (p parameters, n runs, B bootstrap refits):
    - `names` (static): parameter names, e.g. ("EI_u", "EI_w", "sharpness").
    - `criterion`, `stiffness` (static): the options fitted.
    - `theta`: (p,) optimum in the fit's log parameters; `value`: (p,) physical values
      (EI in N m^2, sharpness dimensionless, extras as given).
    - `covariance`: (p, p) Laplace covariance of `theta` (inverse Hessian of the negative log
      posterior); `hessian_min_eig`: its Hessian's smallest eigenvalue (> 0 at a minimum).
    - `objective`, `grad_norm`, `steps`, `converged`: optimizer diagnostics.
    - `bootstrap_theta`: (B, p) refits on resampled runs, or None; `bootstrap_converged`: (B,).
    - `margins`: (n,) per-run margins at the optimum (> 0: unstable); `thresholds`: (n,) per-run
      threshold stiffness EI*_i; `misclassified`: number of runs whose label the fitted
      criterion contradicts.
    - `label_interval`: per stiffness name, (low, high) in N m^2: the EI values for which the
      criterion reproduces every label of the runs that stiffness applies to (0 / inf: open).
    - `synthetic` (static): True when fitted to synthetic data.
    """

    names: tuple[str, ...] = eqx.field(static=True)
    criterion: str = eqx.field(static=True)
    stiffness: str = eqx.field(static=True)
    theta: jnp.ndarray
    value: jnp.ndarray
    covariance: jnp.ndarray
    hessian_min_eig: jnp.ndarray
    objective: jnp.ndarray
    grad_norm: jnp.ndarray
    steps: jnp.ndarray
    converged: bool = eqx.field(static=True)
    bootstrap_theta: jnp.ndarray | None
    bootstrap_converged: jnp.ndarray | None
    margins: jnp.ndarray
    thresholds: jnp.ndarray
    misclassified: int = eqx.field(static=True)
    label_interval: tuple = eqx.field(static=True)
    synthetic: bool = eqx.field(static=True)

    def _index(self, name):
        if name not in self.names:
            raise ValueError(f"name = {name!r} is not a fitted parameter; fitted: {self.names}")
        return self.names.index(name)

    def _is_log(self, i):
        return not self.names[i].startswith("extra")

    def laplace_sd(self, name: str) -> float:
        """Laplace sd of `name` in physical units (delta method: value x sd of its log)."""
        i = self._index(name)
        sd = float(np.sqrt(max(float(self.covariance[i, i]), 0.0)))
        return float(self.value[i]) * sd if self._is_log(i) else sd

    def laplace_interval(self, name: str, z: float = 1.0) -> tuple[float, float]:
        """(low, high) = value x exp(-/+ z sd_log): the Laplace interval (z=1: ~68 %)."""
        i = self._index(name)
        sd = float(np.sqrt(max(float(self.covariance[i, i]), 0.0)))
        if not self._is_log(i):
            return float(self.value[i]) - z * sd, float(self.value[i]) + z * sd
        return float(self.value[i]) * math.exp(-z * sd), float(self.value[i]) * math.exp(z * sd)

    def bootstrap_values(self, name: str) -> np.ndarray:
        """(B,) bootstrap refit values of `name` (physical units); empty without bootstrap."""
        if self.bootstrap_theta is None:
            return np.zeros(0)
        i = self._index(name)
        t = np.asarray(self.bootstrap_theta[:, i])
        return np.exp(t) * (EI_SCALE if name.startswith("EI") else 1.0) if self._is_log(i) else t

    def bootstrap_sd(self, name: str) -> float:
        """Bootstrap sd of `name` (physical units); nan without bootstrap."""
        v = self.bootstrap_values(name)
        return float(np.std(v, ddof=1)) if v.size > 1 else float("nan")

    def get(self, name: str) -> float:
        """Fitted value of `name` in physical units."""
        return float(self.value[self._index(name)])

    def summary(self) -> dict:
        """JSON-serialisable summary: values, uncertainties, label intervals, comparisons."""
        measured = _measured()
        out = {
            "criterion": self.criterion if isinstance(self.criterion, str) else "custom",
            "stiffness": self.stiffness,
            "synthetic": self.synthetic,
            "converged": self.converged,
            "steps": int(self.steps),
            "misclassified_runs": int(self.misclassified),
            "n_runs": int(self.margins.size),
            "parameters": {},
        }
        intervals = dict(self.label_interval)
        for name in self.names:
            entry = {
                "value": self.get(name),
                "laplace_sd": self.laplace_sd(name),
                "laplace_68": list(self.laplace_interval(name)),
            }
            if self.bootstrap_theta is not None:
                v = self.bootstrap_values(name)
                entry["bootstrap_sd"] = self.bootstrap_sd(name)
                entry["bootstrap_16_84"] = [
                    float(np.percentile(v, 16)),
                    float(np.percentile(v, 84)),
                ]
            if name in intervals:
                lo, hi = intervals[name]
                entry["label_interval"] = [lo, hi if math.isfinite(hi) else None]
                entry["label_bound"] = _bound_kind(lo, hi)
            if name in measured:
                m, sd = measured[name]
                entry["measured"] = {
                    "ours": self.get(name),
                    "paper": m,
                    "unit": "N m^2",
                    "synthetic": self.synthetic,
                    "note": f"measured {m:.2g} +- {sd:.1g} (Son et al. 2013); fitted "
                    f"{self.criterion} criterion, {self.stiffness} stiffness; "
                    f"{_bound_kind(*intervals.get(name, (0.0, math.inf)))}",
                }
            out["parameters"][name] = entry
        return out

    def table(self) -> str:
        """A plain-text table of the fitted values and their uncertainties."""
        measured = _measured()
        tag = " [SYNTHETIC DATA]" if self.synthetic else ""
        crit = self.criterion if isinstance(self.criterion, str) else "custom"
        lines = [
            f"fit: {crit} criterion, {self.stiffness} stiffness{tag}; "
            f"{int(self.misclassified)}/{int(self.margins.size)} runs misclassified, "
            f"{'converged' if self.converged else 'NOT CONVERGED'} in {int(self.steps)} steps",
            f"{'parameter':<10} {'value':>10} {'laplace sd':>11} {'boot sd':>10} "
            f"{'labels allow':>24} {'measured':>16}",
        ]
        intervals = dict(self.label_interval)
        for name in self.names:
            lo, hi = intervals.get(name, (float("nan"), float("nan")))
            if name not in intervals:
                allow = ""
            elif lo > hi:
                allow = "none (not separable)"
            else:
                allow = f"[{lo:.2e}, {hi:.2e}]"
            meas = "" if name not in measured else "{:.2e} +- {:.1e}".format(*measured[name])
            boot = "-" if self.bootstrap_theta is None else f"{self.bootstrap_sd(name):.2e}"
            lines.append(
                f"{name:<10} {self.get(name):>10.3e} {self.laplace_sd(name):>11.2e} "
                f"{boot:>10} {allow:>24} {meas:>16}"
            )
        return "\n".join(lines)


def _bound_kind(lo, hi) -> str:
    if lo > hi:
        return "labels not separable by this criterion"
    if lo <= 0 and not math.isfinite(hi):
        return "labels give no bound (value set by the prior)"
    if lo <= 0:
        return "labels give an upper bound only (value below it set by the prior)"
    if not math.isfinite(hi):
        return "labels give a lower bound only (value above it set by the prior)"
    return "labels bound it on both sides"


def _label_intervals(pb: _Problem, thresholds) -> tuple:
    t = np.asarray(thresholds)
    y = np.asarray(pb.data.unstable) > 0.5
    pre = np.asarray(pb.data.pre_flick)
    groups = {"EI_u": pre, "EI_w": ~pre} if pb.two else {"EI": np.ones_like(pre)}
    out = []
    for name, g in groups.items():
        hi = float(np.min(t[g & y])) if np.any(g & y) else math.inf
        lo = float(np.max(t[g & ~y])) if np.any(g & ~y) else 0.0
        out.append((name, (lo, hi)))
    return tuple(out)


def _bootstrap_weights(pre_flick, n_boot, seed):
    """(B, n) resampling counts, stratified: each phase's runs resampled within the phase."""
    rng = np.random.default_rng(seed)
    pre = np.asarray(pre_flick)
    w = np.zeros((n_boot, pre.size))
    for g in (pre, ~pre):
        idx = np.flatnonzero(g)
        if idx.size:
            w[:, idx] = rng.multinomial(idx.size, np.full(idx.size, 1.0 / idx.size), n_boot)
    return w


def fit_stiffness(
    data: FitData,
    *,
    criterion="dynamic",
    kh_star=None,
    stiffness="two",
    sharpness=None,
    prior: Prior | None = None,
    extra_init=None,
    n_bootstrap: int = 0,
    seed: int = 0,
    max_steps: int = 500,
    tol: float = 1e-7,
    throw: bool = True,
    progress: bool = False,
    bootstrap_chunk: int = 64,
    gradient: str = "reverse",
) -> StiffnessFit:
    """Fit hook stiffness so a stability criterion explains the run labels (MAP + uncertainty).

    **Arguments:**
    - `data`: `FitData` (per-run hook loads, labels, phases).
    - `criterion`: "dynamic" (k_H < k_H*, paper §III.C), "euler" (static Euler/Greenhill,
      `jaxflick.hook.euler_criterion`; Son et al. 2013) or a callable
      `(force, torque, EI, length) -> F/F_cr + (M/M_cr)^2`.
    - `kh_star`: for "dynamic": (n,) critical k_H* per run, or a differentiable callable
      `kh_star(ei_run, extra) -> (n,)` (with `extra_init`, its fitted parameters).
    - `stiffness`: "two" (EI_u for pre-flick runs, EI_w for post-flick) or "single".
    - `sharpness`: fixed logistic sharpness beta, or None to fit it (with the prior).
    - `prior`: `Prior` (default: the documented weak prior).
    - `n_bootstrap`, `seed`: stratified bootstrap refits over runs (0: Laplace only).
    - `max_steps`, `tol`: L-BFGS iteration cap and gradient-norm tolerance.
    - `throw`: raise `RuntimeError` when the main fit does not converge.
    - `progress`: show a tqdm bar over the bootstrap refits.
    - `bootstrap_chunk`: refits per vmapped batch (the last batch is padded: one compilation).
    - `gradient`: "reverse" (jax.grad) or "forward" (the objective's gradient by jax.jacfwd,
      and its Hessian forward-over-forward): for a callable `kh_star` that supports forward
      mode only, such as `stability.critical_kh_batch` (implicit derivative of a while_loop).

    **Returns:** `StiffnessFit`.
    """
    pb = _problem(data, criterion, kh_star, stiffness, sharpness, prior, extra_init, gradient)
    if int(n_bootstrap) != n_bootstrap or n_bootstrap < 0:
        raise ValueError(f"n_bootstrap = {n_bootstrap!r} is invalid: it must be an integer >= 0")
    if int(max_steps) != max_steps or max_steps < 1:
        raise ValueError(f"max_steps = {max_steps!r} is invalid: it must be an integer >= 1")
    check_range("tol", tol, low=0.0)
    theta0 = _theta0(pb)
    ones = jnp.ones(data.n)
    theta, value, gnorm, steps = _solve(theta0, pb, ones, int(max_steps), float(tol))
    converged = bool(gnorm <= 10 * tol)
    if throw and not converged:
        raise RuntimeError(
            f"stiffness fit did not converge: |grad| = {float(gnorm):.3g} > {10 * tol:.3g} after "
            f"{int(steps)} steps (raise max_steps, or pass throw=False to inspect it)"
        )
    hess = _hessian(theta, pb, ones)
    eig = np.linalg.eigvalsh(np.asarray(hess))
    cov = np.linalg.inv(np.asarray(hess)) if eig[0] > 0 else np.full(hess.shape, np.nan)
    boot = boot_ok = None
    if n_bootstrap:
        w = _bootstrap_weights(data.pre_flick, int(n_bootstrap), seed)
        chunk = min(int(bootstrap_chunk), int(n_bootstrap))
        thetas, oks = [], []
        from tqdm.auto import tqdm

        bar = tqdm(total=int(n_bootstrap), desc="bootstrap", unit="fit", disable=not progress)
        for start in range(0, int(n_bootstrap), chunk):
            wb = w[start : start + chunk]
            pad = chunk - wb.shape[0]  # pad the last chunk: same shape, no recompilation
            wb = np.concatenate([wb, np.repeat(wb[:1], pad, 0)]) if pad else wb
            tb, _, gb, _ = _solve(theta, pb, jnp.asarray(wb), int(max_steps), float(tol))
            thetas.append(np.asarray(tb)[: chunk - pad])
            oks.append(np.asarray(gb)[: chunk - pad] <= 10 * tol)
            bar.update(chunk - pad)
        bar.close()
        boot, boot_ok = jnp.asarray(np.concatenate(thetas)), jnp.asarray(np.concatenate(oks))
    m = _margins_jit(theta, pb)
    thr = _thresholds(theta, pb)
    y = np.asarray(data.unstable) > 0.5
    miscl = int(np.sum((np.asarray(m) > 0) != y))
    phys = np.asarray(theta).copy()
    n_log = pb.n_ei + (pb.fixed_sharpness is None)
    phys[: pb.n_ei] = EI_SCALE * np.exp(phys[: pb.n_ei])
    phys[pb.n_ei : n_log] = np.exp(phys[pb.n_ei : n_log])
    return StiffnessFit(
        names=pb.names,
        criterion=pb.criterion,
        stiffness=stiffness,
        theta=theta,
        value=jnp.asarray(phys),
        covariance=jnp.asarray(cov),
        hessian_min_eig=jnp.asarray(eig[0]),
        objective=value,
        grad_norm=gnorm,
        steps=steps,
        converged=converged,
        bootstrap_theta=boot,
        bootstrap_converged=boot_ok,
        margins=m,
        thresholds=thr,
        misclassified=miscl,
        label_interval=_label_intervals(pb, thr),
        synthetic=bool(data.synthetic),
    )
