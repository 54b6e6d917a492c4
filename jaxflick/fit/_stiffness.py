"""`fit_stiffness`: the maximum-posterior stiffness, its Laplace, bootstrap and profile
uncertainty, and the per-run diagnostics (`StiffnessFit`)."""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._validate import check_range
from ._likelihood import (
    EI_SCALE,
    FitData,
    Prior,
    _margins_jit,
    _Problem,
    _problem,
    _run_loglik,
    _theta0,
    _thresholds,
)
from ._optimize import _hessian, _solve
from ._profile import ProfileInterval, profile_intervals

__all__ = ["FIT_RESULTS", "StiffnessFit", "fit_stiffness"]

#: reasons indexed by `StiffnessFit.result` (and `bootstrap_result`); 0 = successful
FIT_RESULTS = (
    "successful",
    "L-BFGS stopped at max_steps with |grad| above 10 tol",
    "non-finite objective or gradient",
)


def _fit_result(gnorm, tol):
    """Result code(s) of `FIT_RESULTS` from the final gradient norm(s)."""
    g = np.asarray(gnorm)
    return np.where(~np.isfinite(g), 2, np.where(g <= 10 * tol, 0, 1)).astype(int)


class StiffnessFit(eqx.Module):
    """Result of `fit_stiffness`: posterior mode, profile, Laplace and bootstrap uncertainty.

    **Fields** (p parameters, n runs, B bootstrap refits):
    - `names` (static): parameter names, e.g. ("EI_u", "EI_w", "sharpness").
    - `criterion`, `stiffness` (static): the options fitted.
    - `theta`: (p,) optimum in the fit's log parameters; `value`: (p,) physical values
      (EI in N m^2, sharpness dimensionless, extras as given).
    - `covariance`: (p, p) Laplace covariance of `theta` (inverse Hessian of the negative log
      posterior); `hessian_min_eig`: its Hessian's smallest eigenvalue (> 0 at a minimum).
    - `objective`, `grad_norm`, `steps`: optimizer diagnostics; `result`: int code of the
      main fit indexing `FIT_RESULTS` (0 successful; `converged` is `result == 0`).
    - `bootstrap_theta`: (B, p) refits on resampled runs, or None; `bootstrap_result`: (B,)
      codes of the refits (`bootstrap_converged`: (B,) bool, code 0).
    - `margins`: (n,) per-run margins at the optimum (> 0: unstable); `thresholds`: (n,) per-run
      threshold stiffness EI*_i; `misclassified`: number of runs whose label the fitted
      criterion contradicts.
    - `label_interval`: per stiffness name, (low, high) in N m^2: the EI values for which the
      criterion reproduces every label of the runs that stiffness applies to (0 / inf: open).
    - `synthetic` (static): True when fitted to synthetic data.
    - `loglik`: (n,) per-run log-likelihood of the labels at the optimum (for
      `compare_criteria`).
    - `profile` (static): per stiffness name, its `ProfileInterval` (profile likelihood:
      a value with 68 % / 95 % intervals, or a one-sided bound); () when not computed.

    The posterior mode `value` of a stiffness the labels bound from one side only is set by
    the prior; report `profile` (`interval`, `table`, `summary`) instead.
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
    result: int = eqx.field(static=True)
    bootstrap_theta: jnp.ndarray | None
    bootstrap_result: jnp.ndarray | None
    margins: jnp.ndarray
    thresholds: jnp.ndarray
    misclassified: int = eqx.field(static=True)
    label_interval: tuple = eqx.field(static=True)
    synthetic: bool = eqx.field(static=True)
    loglik: jnp.ndarray
    profile: tuple = eqx.field(static=True, default=())

    @property
    def converged(self) -> bool:
        """The main fit reached its tolerance (`result == 0`)."""
        return self.result == 0

    @property
    def bootstrap_converged(self) -> jnp.ndarray | None:
        """(B,) bool: each bootstrap refit reached its tolerance; None without bootstrap."""
        return None if self.bootstrap_result is None else self.bootstrap_result == 0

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

    def interval(self, name: str) -> ProfileInterval | None:
        """The profile-likelihood `ProfileInterval` of stiffness `name` (None if not profiled)."""
        return dict(self.profile).get(name)

    def summary(self) -> dict:
        """JSON-serialisable summary: per stiffness a value with intervals, or a bound."""
        out = {
            "criterion": self.criterion if isinstance(self.criterion, str) else "custom",
            "stiffness": self.stiffness,
            "synthetic": self.synthetic,
            "converged": self.converged,
            "steps": int(self.steps),
            "misclassified_runs": int(self.misclassified),
            "n_runs": int(self.margins.size),
            "log_likelihood": float(np.sum(np.asarray(self.loglik))),
            "parameters": {},
        }
        intervals = dict(self.label_interval)
        for name in self.names:
            entry = {"posterior_mode": self.get(name)}
            prof = self.interval(name)
            if prof is not None:
                fin = lambda v: v if math.isfinite(v) else None  # noqa: E731
                entry["kind"] = prof.kind
                entry["estimate"] = fin(prof.estimate)
                entry["interval_68"] = [fin(v) for v in prof.interval_68]
                entry["interval_95"] = [fin(v) for v in prof.interval_95]
                entry["statement"] = prof.describe()
            else:
                entry["laplace_68"] = list(self.laplace_interval(name))
            entry["laplace_sd"] = self.laplace_sd(name)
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
            out["parameters"][name] = entry
        return out

    def table(self) -> str:
        """A plain-text table: every stiffness as a value with intervals or as a bound."""
        tag = " [SYNTHETIC DATA]" if self.synthetic else ""
        crit = self.criterion if isinstance(self.criterion, str) else "custom"
        lines = [
            f"fit: {crit} criterion, {self.stiffness} stiffness{tag}; "
            f"{int(self.misclassified)}/{int(self.margins.size)} runs misclassified, "
            f"log-likelihood {float(np.sum(np.asarray(self.loglik))):.3f}, "
            f"{'converged' if self.converged else 'NOT CONVERGED'} in {int(self.steps)} steps",
        ]
        intervals = dict(self.label_interval)
        for name in self.names:
            prof = self.interval(name)
            if prof is not None:
                lines.append(f"  {name:<9} {prof.describe()} [N m^2, profile likelihood]")
            else:
                boot = (
                    ""
                    if self.bootstrap_theta is None
                    else f", boot sd {self.bootstrap_sd(name):.2e}"
                )
                lines.append(
                    f"  {name:<9} {self.get(name):.3e} (laplace sd {self.laplace_sd(name):.2e}"
                    f"{boot}; posterior mode with the prior)"
                )
            if name in intervals:
                lo, hi = intervals[name]
                allow = "none (not separable)" if lo > hi else f"[{lo:.2e}, {hi:.2e}]"
                lines.append(f"  {'':<9} labels allow {allow}: {_bound_kind(lo, hi)}")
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
    mislabel: float = 0.0,
    profile: bool = True,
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
    - `throw`: raise `RuntimeError` when the main fit fails (else see `result`).
    - `progress`: show a tqdm bar over the bootstrap refits.
    - `bootstrap_chunk`: refits per vmapped batch (the last batch is padded: one compilation).
    - `gradient`: "reverse" (jax.grad) or "forward" (the objective's gradient by jax.jacfwd,
      and its Hessian forward-over-forward): for a callable `kh_star` that supports forward
      mode only, such as `stability.critical_kh_batch` (implicit derivative of a while_loop).
    - `mislabel`: rate e in [0, 0.5) at which a label is wrong whatever the margin.
    - `profile`: compute the profile-likelihood interval or bound of every stiffness
      (`StiffnessFit.profile`; one vmapped batch of refits per stiffness).

    **Returns:** `StiffnessFit`.
    **Raises:** `ValueError` for bad arguments; `RuntimeError` when the main fit fails and
    `throw`.
    """
    pb = _problem(
        data, criterion, kh_star, stiffness, sharpness, prior, extra_init, gradient, mislabel
    )
    if int(n_bootstrap) != n_bootstrap or n_bootstrap < 0:
        raise ValueError(f"n_bootstrap = {n_bootstrap!r} is invalid: it must be an integer >= 0")
    if int(max_steps) != max_steps or max_steps < 1:
        raise ValueError(f"max_steps = {max_steps!r} is invalid: it must be an integer >= 1")
    check_range("tol", tol, low=0.0)
    theta0 = _theta0(pb)
    ones = jnp.ones(data.n)
    theta, value, gnorm, steps = _solve(theta0, pb, ones, int(max_steps), float(tol))
    result = int(_fit_result(gnorm, tol))
    if throw and result:
        raise RuntimeError(
            f"stiffness fit failed ({FIT_RESULTS[result]}): |grad| = {float(gnorm):.3g}, "
            f"10 tol = {10 * tol:.3g}, after {int(steps)} steps (raise max_steps, or pass "
            "throw=False to inspect it)"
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
            oks.append(_fit_result(np.asarray(gb)[: chunk - pad], tol))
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
        result=result,
        bootstrap_theta=boot,
        bootstrap_result=boot_ok,
        margins=m,
        thresholds=thr,
        misclassified=miscl,
        label_interval=_label_intervals(pb, thr),
        synthetic=bool(data.synthetic),
        loglik=_loglik_jit(theta, pb),
        profile=tuple((p.name, p) for p in profile_intervals(pb, theta)) if profile else (),
    )


@eqx.filter_jit
def _loglik_jit(theta, pb: _Problem):
    return _run_loglik(theta, pb)
