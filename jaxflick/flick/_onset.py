"""Onset of the flick in the coupled model: k_H**, where the leading Floquet multiplier of
the forward run's periodic orbit crosses the unit circle.

k_H** is the root of max|multiplier|(k_H) - 1 (`floquet`) by the Illinois (safeguarded false
position) iteration inside a bracket; each k_H's orbit starts from its own warm-up
(`periodic_orbit`). References: docs/references.md, "Coupled model, its stability".
"""

from __future__ import annotations

import sys
import time

import equinox as eqx
import jax.numpy as jnp

from .._validate import check_range
from ._floquet import FloquetResult, floquet, periodic_orbit
from ._model import FlickSwimmer
from ._return_map import _TWO_PI, DEFAULT_PIECES, DEFAULT_STEPS, _check_int, _check_model
from ._stiffness import ConstantStiffness

__all__ = ["CriticalResult", "OnsetNotBracketedError", "critical_kh", "with_k_h"]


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
    ends); `bracket` (2,) the last interval holding the root; `multipliers` (k,) complex at
    k_h, `multipliers_below` / `multipliers_above` (k,) at k_h (1 -+ `probe`; nan without);
    `angle` (rad per revolution, |arg| of the critical multiplier) and `frequency` (Hz,
    angle / (2 pi period): the rate at which the growing mode turns relative to the orbit);
    `period` (s, of the orbit at k_h); `complex_pair` (bool: the critical multiplier is
    complex, a Neimark-Sacker crossing); `residual` (max|multiplier| - 1 at k_h); `analyses`
    (Floquet analyses run, each an orbit by Newton-Krylov and an Arnoldi iteration); `jvps`
    (JVPs of P in all); `k_values`, `spectral_radii` (analyses,) every analysed k_H and its
    max|multiplier|, in k_H order; `analysis` (the `FloquetResult` at k_h: orbit,
    multipliers, modes).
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


class OnsetNotBracketedError(ValueError):
    """`critical_kh`'s `k_range` does not bracket k_H** (no change of stability over it)."""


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
    _check_model(model)
    lo, hi = (float(k) for k in k_range)
    check_range("k_range[0]", lo, high=100.0)
    check_range("k_range[1]", hi, low=lo, high=100.0)
    if probe is not None:
        check_range("probe", probe, high=0.5, high_inclusive=False)
    check_range("k_tol", k_tol, high=0.1)
    _check_int("max_iterations", max_iterations, 1)
    done = {}  # k -> FloquetResult
    t0 = time.perf_counter()

    def analyse(k):
        # each k_H from its own start (`periodic_orbit`'s warm-up from `initial_state`): the
        # orbit of another k_H carries another static hook twist, and the map from it alone
        # meets psi_dot < 0 while that twist settles
        m = with_k_h(model, k)
        orbit = periodic_orbit(
            m, n_steps=n_steps, richardson=richardson, pieces=pieces, **orbit_kwargs
        )
        fl = floquet(m, n_multipliers=n_multipliers, krylov_dim=krylov_dim, orbit=orbit)
        done[k] = fl
        if progress:
            print(
                f"critical_kh: analysis {len(done)}: k_H = {k:.6f}, max|multiplier| = "
                f"{float(fl.spectral_radius):.6f} ({time.perf_counter() - t0:.0f} s)",
                file=sys.stderr,
                flush=True,
            )
        return float(fl.spectral_radius) - 1.0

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
        iterations=jnp.asarray(it),
        bracket=jnp.asarray(sorted((a, b))),
        multipliers=fl.multipliers,
        multipliers_below=side_below,
        multipliers_above=side_above,
        angle=fl.angle,
        frequency=fl.angle / (_TWO_PI * period),
        period=period,
        complex_pair=jnp.abs(jnp.imag(lead)) > 1e-8 * jnp.abs(lead),
        residual=jnp.asarray(gc),
        analyses=jnp.asarray(len(done)),
        jvps=jnp.asarray(sum(int(f.orbit.jvps) + int(f.krylov_steps) for f in done.values())),
        k_values=jnp.asarray(sorted(done)),
        spectral_radii=jnp.asarray([float(done[k].spectral_radius) for k in sorted(done)]),
        analysis=fl,
    )
