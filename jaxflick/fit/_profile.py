"""Profile-likelihood intervals of the stiffnesses, bounds where the labels bound one side
only, and the likelihood ratio of two criteria with its uncertainty (docs/references.md,
"Stiffness fits").

The profile of stiffness j is the objective minimized over every other parameter with EI_j
fixed, without the prior of EI_j (the priors of the sharpness and of the other stiffnesses
stay: they only regularize nuisance parameters). Its rise above the minimum, 2 Delta, is
compared with the chi-square(1) quantiles 0.989 (68.3 %) and 3.841 (95 %) (Wilks). A side
on which the profile never rises that far inside 1e-28..1e-22 N m^2 is open: the labels
give a bound there, and no value is reported.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from ._likelihood import EI_SCALE, _Problem
from ._optimize import _profile_values

__all__ = ["CriterionComparison", "ProfileInterval", "compare_criteria"]

# chi-square(1) quantiles of the 68.27 % and 95 % levels (2 x the profile's rise)
LEVELS = {0.68: 0.98889, 0.95: 3.84146}
_PROFILE_BRACKET = (1e-28, 1e-22)  # N m^2, far outside any hook's stiffness
_N_GRID = 49  # per stage: a coarse grid over the bracket, then a fine one around the minimum


class ProfileInterval(NamedTuple):
    """Profile-likelihood result for one stiffness (N m^2).

    **Attributes:**
    - `name`: "EI_u", "EI_w" or "EI".
    - `kind`: "value" (bounded on both sides at 95 %), "upper bound", "lower bound" or
      "unbounded" (the labels do not constrain it; whatever the fit returns is the prior).
    - `estimate`: the profile minimum (maximum-likelihood value), nan unless `kind` is "value".
    - `interval_68`, `interval_95`: (low, high); an open side is 0 (low) or inf (high).
    """

    name: str
    kind: str
    estimate: float
    interval_68: tuple[float, float]
    interval_95: tuple[float, float]

    def describe(self) -> str:
        """One line: the value with its intervals, or the bound."""
        lo, hi = self.interval_95
        if self.kind == "value":
            a, b = self.interval_68
            return f"{self.estimate:.3e} (68 %: {a:.2e}-{b:.2e}; 95 %: {lo:.2e}-{hi:.2e})"
        if self.kind == "upper bound":
            return f"< {hi:.2e} (95 %; upper bound only: the labels set no lower limit)"
        if self.kind == "lower bound":
            return f"> {lo:.2e} (95 %; lower bound only: the labels set no upper limit)"
        return "not constrained by the labels (any value is the prior's)"


def _crossings(x, delta, level):
    """(low, high) where `delta` (G,) first exceeds `level` left and right of its minimum,
    linearly interpolated in x; 0 / inf (in EI) where it never does."""
    k = int(np.argmin(delta))
    lo = hi = None
    for i in range(k, 0, -1):
        if delta[i - 1] > level:
            t = (level - delta[i]) / (delta[i - 1] - delta[i])
            lo = x[i] + t * (x[i - 1] - x[i])
            break
    for i in range(k, x.size - 1):
        if delta[i + 1] > level:
            t = (level - delta[i]) / (delta[i + 1] - delta[i])
            hi = x[i] + t * (x[i + 1] - x[i])
            break
    to_ei = lambda v: EI_SCALE * math.exp(v)  # noqa: E731
    return (0.0 if lo is None else to_ei(lo), math.inf if hi is None else to_ei(hi))


def _estimate(x, delta):
    """Minimum of the profile: a parabola through the lowest grid point and its neighbours."""
    k = int(np.argmin(delta))
    if 0 < k < x.size - 1:
        (x0, x1, x2), (y0, y1, y2) = x[k - 1 : k + 2], delta[k - 1 : k + 2]
        # vertex of the parabola through three (possibly unevenly spaced) points
        num = (x1 - x0) ** 2 * (y1 - y2) - (x1 - x2) ** 2 * (y1 - y0)
        den = (x1 - x0) * (y1 - y2) - (x1 - x2) * (y1 - y0)
        if den != 0:
            xv = x1 - 0.5 * num / den
            if x0 <= xv <= x2:
                return EI_SCALE * math.exp(xv)
    return EI_SCALE * math.exp(x[k])


def profile_intervals(pb: _Problem, theta_hat, *, max_steps=200, tol=1e-7) -> tuple:
    """`ProfileInterval` of every stiffness of problem `pb` (optimum `theta_hat`)."""
    bracket = [math.log(b / EI_SCALE) for b in _PROFILE_BRACKET]
    names = pb.names[: pb.n_ei]
    out = []

    def profile(j, a, b):
        x = np.linspace(a, b, _N_GRID)
        v, _ = _profile_values(
            jnp.asarray(theta_hat), pb, jnp.asarray(x), jnp.asarray(j), int(max_steps), float(tol)
        )
        return x, np.asarray(v)

    for j, name in enumerate(names):
        x, v = profile(j, *bracket)
        d = 2.0 * (v - v.min())
        # fine grid over the coarse 95 % region, one coarse step wider on each side
        inside = np.flatnonzero(d <= LEVELS[0.95])
        a = x[max(inside[0] - 1, 0)]
        b = x[min(inside[-1] + 1, x.size - 1)]
        xf, vf = profile(j, a, b)
        # merge: the fine grid inside [a, b], the coarse one outside
        keep = (x < a) | (x > b)
        x = np.concatenate([x[keep], xf])
        v = np.concatenate([v[keep], vf])
        order = np.argsort(x)
        x, v = x[order], v[order]
        delta = 2.0 * (v - float(np.min(v)))
        i68 = _crossings(x, delta, LEVELS[0.68])
        i95 = _crossings(x, delta, LEVELS[0.95])
        lo_open, hi_open = i95[0] == 0.0, math.isinf(i95[1])
        kind = {
            (False, False): "value",
            (True, False): "upper bound",
            (False, True): "lower bound",
            (True, True): "unbounded",
        }[(lo_open, hi_open)]
        est = _estimate(x, delta) if kind == "value" else math.nan
        out.append(ProfileInterval(name, kind, est, i68, i95))
    return tuple(out)


class CriterionComparison(NamedTuple):
    """Likelihood ratio of two fitted criteria on the same runs (Vuong's test).

    **Attributes:**
    - `names`: the two criteria, (a, b).
    - `log_ratio`: sum over runs of log L_a - log L_b at the two fits (> 0: a favoured).
    - `sd`: its standard error, sqrt(n) x the sd of the per-run differences (Vuong 1989).
    - `z`: `log_ratio / sd`; `favoured`: a, b, or "neither" when |z| < 1.96.
    - `n_runs`: the number of runs.
    """

    names: tuple[str, str]
    log_ratio: float
    sd: float
    z: float
    favoured: str
    n_runs: int


def compare_criteria(fit_a, fit_b) -> CriterionComparison:
    """Which criterion the labels favour: the likelihood ratio of two `StiffnessFit`s of the
    same runs, with its uncertainty from the spread of the per-run log-likelihood differences
    (Vuong 1989, docs/references.md). Both fits should have as many parameters.

    **Arguments:** `fit_a`, `fit_b`: `StiffnessFit`s of the same runs.

    **Returns:** `CriterionComparison`.

    **Raises:** `ValueError` when the fits are of different numbers of runs.
    """
    a, b = np.asarray(fit_a.loglik), np.asarray(fit_b.loglik)
    if a.shape != b.shape:
        raise ValueError(f"the fits have {a.size} and {b.size} runs; compare fits of one table")
    d = a - b
    n = d.size
    lr = float(np.sum(d))
    sd = float(math.sqrt(n) * np.std(d, ddof=1)) if n > 1 else math.inf
    z = lr / sd if sd > 0 else (math.copysign(math.inf, lr) if lr else 0.0)
    name_a, name_b = str(fit_a.criterion), str(fit_b.criterion)
    favoured = name_a if z >= 1.96 else name_b if z <= -1.96 else "neither"
    return CriterionComparison((name_a, name_b), lr, sd, z, favoured, n)
