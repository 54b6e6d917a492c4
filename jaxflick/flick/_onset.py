"""Onset of the flick in the coupled model: k_H**, where the leading Floquet multiplier of
the forward run's periodic orbit crosses the unit circle.

k_H** is the root of max|multiplier|(k_H) - 1 (`floquet`) by the Illinois (safeguarded false
position) iteration inside a bracket, each k_H's orbit from its own warm-up (`critical_kh`),
or by the secant iteration from a guess and a slope (`critical_kh_secant`: for costly
resolutions, started from a coarser one's onset).
References: docs/references.md, "Coupled model, its stability".
"""

from __future__ import annotations

import sys
import time

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._validate import check_range
from ._floquet import FloquetResult, floquet, periodic_orbit
from ._model import FlickSwimmer
from ._return_map import _TWO_PI, DEFAULT_PIECES, DEFAULT_STEPS, _check_int, _check_model
from ._stiffness import ConstantStiffness

__all__ = [
    "CriticalResult",
    "OnsetNotBracketedError",
    "critical_kh",
    "critical_kh_secant",
    "with_k_h",
]


def with_k_h(model: FlickSwimmer, k_h: float) -> FlickSwimmer:
    """The model with a constant hook EI = k_h |M_M| L_H (`FlickSwimmer.k_h`); no retrace."""
    check_range("k_h", k_h, high=100.0)
    per_k = model.hook_stiffness.EI(jnp.asarray(0.0)) / model.k_h(0.0)  # |M_M| L_H
    return eqx.tree_at(
        lambda m: m.hook_stiffness, model, ConstantStiffness(float(k_h) * float(per_k))
    )


class CriticalResult(eqx.Module):
    """k_H** of the coupled swimmer, where max|multiplier| of its orbit crosses 1.

    **Attributes:** `k_h` (k_H**); `iterations` (Illinois steps after the bracket's two
    ends, or secant analyses after the first); `bracket` (2,) the last interval holding the
    root; `multipliers` (k,) complex at k_h, `multipliers_below` / `multipliers_above` (k,)
    at k_h (1 -+ `probe`; nan without);
    `angle` (rad per revolution, |arg| of the critical multiplier) and `frequency` (Hz,
    angle / (2 pi period): the rate at which the growing mode turns relative to the orbit);
    `period` (s, of the orbit at k_h); `complex_pair` (bool: the critical multiplier is
    complex, a Neimark-Sacker crossing); `residual` (max|multiplier| - 1 at k_h); `analyses`
    (Floquet analyses run, each an orbit by Newton-Krylov and an Arnoldi iteration); `jvps`
    (JVPs of P in all); `k_values`, `spectral_radii` (analyses,) every analysed k_H and its
    max|multiplier|, in k_H order; `analysis` (the `FloquetResult` at k_h: orbit,
    multipliers, modes); `history` (every analysis' `FloquetResult`, in the order run: the
    iteration, then the side analyses).
    """

    k_h: jnp.ndarray
    iterations: jnp.ndarray
    bracket: jnp.ndarray
    multipliers: jnp.ndarray
    multipliers_below: jnp.ndarray
    multipliers_above: jnp.ndarray
    angle: jnp.ndarray
    frequency: jnp.ndarray
    period: jnp.ndarray
    complex_pair: jnp.ndarray
    residual: jnp.ndarray
    analyses: jnp.ndarray
    jvps: jnp.ndarray
    k_values: jnp.ndarray
    spectral_radii: jnp.ndarray
    analysis: FloquetResult
    history: tuple

    @property
    def bracketed(self) -> bool:
        """Whether `bracket` holds the root (False where a secant search stayed on one side)."""
        return bool(np.all(np.isfinite(np.asarray(self.bracket))))


class OnsetNotBracketedError(ValueError):
    """`critical_kh`'s `k_range` does not bracket k_H** (no change of stability over it)."""


def _analyser(model, progress, floquet_kwargs, orbit_kwargs):
    """(done, analyse): `analyse(k)` runs one Floquet analysis of the model at k_H = k (its
    orbit by `periodic_orbit` with `orbit_kwargs`), stores it in `done` {k: FloquetResult}
    and returns max|multiplier| - 1."""
    done = {}
    t0 = time.perf_counter()

    def analyse(k):
        m = with_k_h(model, k)
        orbit = periodic_orbit(m, **orbit_kwargs)
        fl = floquet(m, orbit=orbit, **floquet_kwargs)
        done[k] = fl
        if progress:
            print(
                f"critical_kh: analysis {len(done)}: k_H = {k:.6f}, max|multiplier| = "
                f"{float(fl.spectral_radius):.6f} ({time.perf_counter() - t0:.0f} s)",
                file=sys.stderr,
                flush=True,
            )
        return float(fl.spectral_radius) - 1.0

    return done, analyse


def _critical_result(done, c, iterations, bracket, probe, analyse):
    """The `CriticalResult` at the last analysed k_H = c, after the side analyses at
    c (1 -+ probe) (none for probe None: nan multipliers)."""
    fl = done[c]
    if probe is None:
        side_below = side_above = jnp.full_like(fl.multipliers, jnp.nan)
    else:
        analyse(c * (1 - probe))
        analyse(c * (1 + probe))
        side_below = done[c * (1 - probe)].multipliers
        side_above = done[c * (1 + probe)].multipliers
    period = fl.orbit.period
    lead = fl.multipliers[0]
    return CriticalResult(
        k_h=jnp.asarray(c),
        iterations=jnp.asarray(iterations),
        bracket=jnp.asarray(bracket),
        multipliers=fl.multipliers,
        multipliers_below=side_below,
        multipliers_above=side_above,
        angle=fl.angle,
        frequency=fl.angle / (_TWO_PI * period),
        period=period,
        complex_pair=jnp.abs(jnp.imag(lead)) > 1e-8 * jnp.abs(lead),
        residual=jnp.asarray(float(fl.spectral_radius) - 1.0),
        analyses=jnp.asarray(len(done)),
        jvps=jnp.asarray(sum(int(f.orbit.jvps) + int(f.krylov_steps) for f in done.values())),
        k_values=jnp.asarray(sorted(done)),
        spectral_radii=jnp.asarray([float(done[k].spectral_radius) for k in sorted(done)]),
        analysis=fl,
        history=tuple(done.values()),
    )


def _check_search(model, probe, k_tol):
    _check_model(model)
    if probe is not None:
        check_range("probe", probe, high=0.5, high_inclusive=False)
    check_range("k_tol", k_tol, high=0.1)


def critical_kh(
    model: FlickSwimmer,
    *,
    k_range=(0.2, 0.6),
    probe: float | None = 0.05,
    k_tol: float = 1e-5,
    max_iterations: int = 20,
    n_multipliers: int = 6,
    krylov_dim: int = 30,
    n_steps: int = DEFAULT_STEPS,
    richardson: int = 0,
    pieces: int = DEFAULT_PIECES,
    progress: bool = False,
    **orbit_kwargs,
) -> CriticalResult:
    """Critical hook stiffness k_H** of the coupled swimmer (module doc).

    The search is tested on a stand-in analysis with a known root and its result by direct
    integration (`run_multiplier` of `simulate` runs on both sides); the multipliers of the
    fixed-step map change with `n_steps`, `pieces` and `richardson` (at the small resolution
    they converge only near 200 steps per revolution, the default). k_H** has been computed
    at the "small" and "helix" resolutions (benchmarks/results_flick_onset_trace.md); read
    it against the rigid k_H* of the same discretization (`rigid_flagellum_swimmer`).

    The root of g(k_H) = max|multiplier|(k_H) - 1 of `floquet`, inside `k_range` (the soft
    end unstable, g > 0, and the stiff end stable, g < 0), by the Illinois iteration (false
    position with the retained end's value halved when it is kept twice: superlinear and
    never leaves the bracket); the multipliers on both sides come from two more analyses.

    **Arguments:** `model` (template: its hook EI is replaced, `with_k_h`); `k_range` (lo,
    hi), 0 < lo < hi; `probe` relative offset of the side analyses, in (0, 0.5), or None for
    none (a sweep that needs k_H** only: two analyses fewer; the side multipliers are nan); `k_tol`
    (stop when the bracket or the step is below k_tol x k_H); `max_iterations`;
    `n_multipliers`, `krylov_dim`, `n_steps`, `richardson`, `pieces` as `floquet`;
    `progress` (print each analysis' k_H and max|multiplier| to stderr as it finishes);
    `orbit_kwargs` for `periodic_orbit`.
    **Returns:** `CriticalResult`.
    **Raises:** `ValueError` for bad arguments, `OnsetNotBracketedError` (a `ValueError`)
    for no sign change of g over `k_range`;
    `RuntimeError` if the iteration does not converge.
    """
    _check_search(model, probe, k_tol)
    _check_int("max_iterations", max_iterations, 1)
    lo, hi = (float(k) for k in k_range)
    check_range("k_range[0]", lo, high=100.0)
    check_range("k_range[1]", hi, low=lo, high=100.0)
    # each k_H from its own start (`periodic_orbit`'s warm-up from `initial_state`): the
    # orbit of another k_H carries another static hook twist, and the map from it alone
    # meets psi_dot < 0 while that twist settles
    done, analyse = _analyser(
        model,
        progress,
        dict(n_multipliers=n_multipliers, krylov_dim=krylov_dim),
        dict(orbit_kwargs, n_steps=n_steps, richardson=richardson, pieces=pieces),
    )
    g_hi = analyse(hi)
    g_lo = analyse(lo)
    if not (g_lo > 0.0 > g_hi):
        raise OnsetNotBracketedError(
            f"k_range = ({lo}, {hi}) does not bracket k_H**: max|multiplier| - 1 is {g_lo:+.3e} "
            f"at {lo} and {g_hi:+.3e} at {hi}; need > 0 at the soft end, < 0 at the stiff end"
        )
    a, ga, b, gb = lo, g_lo, hi, g_hi
    side = 0
    c, gc = b, gb
    it = 0
    while True:
        if it >= max_iterations:
            raise RuntimeError(
                f"critical_kh: no convergence in {max_iterations} iterations; bracket "
                f"({a:.6g}, {b:.6g}), g = ({ga:+.2e}, {gb:+.2e})"
            )
        c_new = (a * gb - b * ga) / (gb - ga)
        step = abs(c_new - c)
        c = c_new
        gc = analyse(c)
        it += 1
        if gc * gb > 0:  # c replaces b; a kept
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:  # c replaces a; b kept
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
        if gc == 0.0 or abs(b - a) <= k_tol * c or step <= k_tol * c:
            break
    return _critical_result(done, c, it, sorted((a, b)), probe, analyse)


def critical_kh_secant(
    model: FlickSwimmer,
    k_start: float,
    slope: float,
    *,
    probe: float | None = None,
    k_tol: float = 1e-3,
    max_analyses: int = 8,
    n_multipliers: int = 6,
    krylov_dim: int = 30,
    n_steps: int = DEFAULT_STEPS,
    richardson: int = 0,
    pieces: int = DEFAULT_PIECES,
    progress: bool = False,
    **orbit_kwargs,
) -> CriticalResult:
    """k_H** by the secant iteration on g(k_H) = max|multiplier|(k_H) - 1, from a guess.

    For resolutions where one analysis is too costly for a bracketed search
    (`critical_kh`): started at a coarser resolution's k_H** with its slope, it needs two
    analyses where the onset moved little. The first analysis at `k_start`, the second one
    Newton step on with dg/dk_H = -`slope`, then secant steps on the last two analyses; each
    orbit from its own warm-up, as in `critical_kh` (at the fine resolution the warm-up from
    the previous k_H's orbit left a transient that turned the motor backward). It stops when
    the secant root of the last two analyses is within k_tol x k_H of the last analysed k_H,
    which it returns with its multipliers: the slope that decides the stop is measured at
    this resolution, not the given one.

    **Arguments:** `model` (template, as `critical_kh`); `k_start` (> 0); `slope`
    (-d max|multiplier| / d k_H at the onset, > 0: a stiffer hook is more stable); `probe` (as
    `critical_kh`; default None: no side analyses); `k_tol`; `max_analyses` (>= 2, the
    side analyses apart); the rest as `critical_kh`.
    **Returns:** `CriticalResult`; its `bracket` is the closest pair of analysed k_H on
    both sides of the root (nan where every analysis fell on one side: the root is then
    extrapolated by the last secant step), `iterations` the analyses after the first.
    **Raises:** `ValueError` for bad arguments; `RuntimeError` if the iteration does not
    converge in `max_analyses` or leaves k_H > 0.
    """
    _check_search(model, probe, k_tol)
    _check_int("max_analyses", max_analyses, 2)
    check_range("k_start", k_start, high=100.0)
    check_range("slope", slope, high=1e3)
    done, analyse = _analyser(
        model,
        progress,
        dict(n_multipliers=n_multipliers, krylov_dim=krylov_dim),
        dict(orbit_kwargs, n_steps=n_steps, richardson=richardson, pieces=pieces),
    )
    ks, gs = [float(k_start)], []
    while True:
        gs.append(analyse(ks[-1]))
        if len(ks) == 1:
            k_next = ks[-1] + gs[-1] / float(slope)
        else:
            dg = gs[-1] - gs[-2]
            if dg == 0.0:
                raise RuntimeError(
                    f"critical_kh_secant: max|multiplier| is the same at k_H = {ks[-2]:.6g} "
                    f"and {ks[-1]:.6g}; no secant step"
                )
            k_next = ks[-1] - gs[-1] * (ks[-1] - ks[-2]) / dg
            if gs[-1] == 0.0 or abs(k_next - ks[-1]) <= k_tol * ks[-1]:
                break
        if len(ks) >= max_analyses:
            raise RuntimeError(
                f"critical_kh_secant: no convergence in {max_analyses} analyses; k_H "
                f"{[round(k, 6) for k in ks]}, max|multiplier| - 1 {[f'{g:+.2e}' for g in gs]}"
            )
        if not k_next > 0.0:
            raise RuntimeError(
                f"critical_kh_secant: the secant step left k_H > 0 (k_H = {k_next:.4g}); start "
                "closer to the onset or give its slope"
            )
        ks.append(k_next)
    pairs = [(a, b) for a, ga in zip(ks, gs) for b, gb in zip(ks, gs) if a < b and ga * gb < 0]
    bracket = min(pairs, key=lambda p: p[1] - p[0]) if pairs else (np.nan, np.nan)
    return _critical_result(done, ks[-1], len(ks) - 1, bracket, probe, analyse)
