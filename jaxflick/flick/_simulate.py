"""Time stepping of the coupled swimmer (`_dynamics`): `simulate` and its compiled chunks.

The W-methods of `jaxflick.rod.rosenbrock_solve` with the hydrodynamic matrices frozen in the
Jacobian: by default ROS2, the matrices evaluated once per attempted step (at its stage
point) and reused at the start of the next step; or the third-order ROS34PW2, the matrices
at every stage (`simulate`'s `stepper`).
"""

from __future__ import annotations

import time

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._validate import check_range
from ..rod import rosenbrock_solve
from ._dynamics import _derivs, _mats_of, _project, _rhs, _sizes, initial_state
from ._model import FlickSwimmer

__all__ = ["SIMULATE_RESULTS", "STEPPERS", "FlickSolution", "simulate"]


def _atol(model, atol):
    n = _sizes(model)
    nh = model.n_hook
    pos = jnp.full((n, 3), atol).at[:nh].multiply(0.1)  # hook nodes: 0.1 x (L_H << L)
    return jnp.concatenate([jnp.full(8, atol), pos.reshape(-1), jnp.full(4 * n, atol)])


#: time steppers of `simulate`
STEPPERS = ("reuse", "baseline", "ros34pw2")


@eqx.filter_jit
def _integrate(
    model,
    t0,
    v0,
    ts,
    rtol,
    atol,
    dt0,
    dt_max,
    max_steps,
    stepper="reuse",
    jacobian="coloured",
    controller=None,
):
    if stepper == "baseline":  # matrices at every evaluation of f (two per accepted step)
        fun, derivs, aux = (
            lambda t, v: _rhs(model, t, v),
            lambda t, v: _derivs(model, t, v, None, jacobian),
            None,
        )
    else:  # "reuse": matrices once per attempted step, at the stage point, reused at the next
        # step; "ros34pw2": at each of its stage points and at the accepted state
        fun, derivs, aux = (
            lambda t, v, mats: _rhs(model, t, v, mats),
            lambda t, v, mats: _derivs(model, t, v, mats, jacobian),
            lambda v: _mats_of(model, v),
        )
    ys, st = rosenbrock_solve(
        fun,
        t0,
        v0,
        ts,
        rtol=rtol,
        atol=_atol(model, atol),
        dt0=dt0,
        dt_max=dt_max,
        max_steps=max_steps,
        project=lambda v: _project(model, v),
        derivs=derivs,
        aux=aux,
        method="ros34pw2" if stepper == "ros34pw2" else "ros2",
        controller=controller,
    )
    return ys, st


#: reasons of `FlickSolution.result` (index = code; 0: the run reached its last save time
#: or its `stop`)
SIMULATE_RESULTS = (
    "successful",
    "max_steps reached between two save times (raise max_steps or loosen rtol/atol)",
    "non-finite state (the step control failed)",
)


class FlickSolution(eqx.Module):
    """Saved states of `simulate`.

    **Attributes:**
    - `ts`: (T,) s; `ys`: (T, n_state) flat states (`unpack`); both end at a stop or a
      failure.
    - `num_steps`, `num_rejected`: accepted and rejected steps.
    - `wall_time`: seconds (host) of the run.
    - `stop_time`: the saved time at which `simulate`'s `stop` fired (nan if it did not).
    - `result`: code indexing `SIMULATE_RESULTS` (0: successful).
    """

    ts: np.ndarray
    ys: np.ndarray
    num_steps: int
    num_rejected: int
    wall_time: float
    stop_time: float = float("nan")
    result: int = 0


def simulate(
    model: FlickSwimmer,
    ts,
    *,
    state0=None,
    tilt: float = 0.05,
    rtol: float = 1e-3,
    atol: float = 1e-3,
    dt0: float = 1e-6,
    dt_max: float = 1e-4,
    max_steps: int = 20_000,
    chunk: int = 10,
    stop=None,
    progress: bool = False,
    stepper: str = "reuse",
    jacobian: str = "coloured",
    controller: str | None = None,
    throw: bool = True,
) -> FlickSolution:
    """Integrate the swimmer over the save times `ts` (s, strictly increasing).

    **Arguments:** `model`, `ts` (T,) s, `state0` (flat; default `initial_state(model,
    tilt)`), `tilt` (initial hook deflection, rad, in [0, pi/2]), `rtol`/`atol` (step
    control; atol in micrometres for positions, 0.1 x for hook nodes), `dt0`, `dt_max` (s),
    `max_steps` (attempts per chunk), `chunk` (save times per compiled call; progress is
    reported between chunks), `stop` (optional `stop(t, v) -> bool`, checked at every saved
    state after each chunk: the run ends at the first saved state where it is true, e.g.
    when the hook touches itself, `hook_contact`), `progress` (tqdm bar), `stepper`
    ("reuse": ROS2 with the hydrodynamic matrices evaluated once per attempted step, at
    its stage point, and reused for f and J at the start of the next step
    (`rosenbrock_solve`'s `aux`; second order); "baseline": the matrices at every
    evaluation of f, two per accepted step; "ros34pw2": the third-order, 4-stage W-method
    ROS34PW2, the matrices at each stage point and accepted state, fewer steps, each
    costing about three times a ROS2 step (a flick's time converges at rtol 1e-3 with it,
    at 1e-4 with ROS2; benchmarks/results_flick_steps.md, results_flick_resolution.md),
    `jacobian` ("coloured": the banded elastic part by 22 directional derivatives,
    `elastic_jacobian`, the contact part through the rod nodes' positions and only while in
    contact; "dense": jacfwd over the whole state; equal to round-off), `controller`
    (step-size control, `jaxflick.rod.rosenbrock_solve`, which checks it: "pi" or the
    elementary "i"; None: the stepper's default, "pi" for "ros34pw2", "i" for ROS2), `throw`
    (raise on a failure; False: return the states of the chunks before it, with the
    failure's code in `result`).
    **Returns:** `FlickSolution` (`ts` and `ys` end at the stop or the failure).
    **Raises:** `RuntimeError` with the reason (`SIMULATE_RESULTS`) when a chunk fails and
    `throw` is True.
    """
    ts = np.asarray(ts, dtype=float)
    if ts.ndim != 1 or ts.size < 2 or np.any(np.diff(ts) <= 0):
        raise ValueError(f"ts must be strictly increasing, 1-D, >= 2 times; got {ts.shape}")
    for name, val in (("rtol", rtol), ("atol", atol), ("dt0", dt0), ("dt_max", dt_max)):
        check_range(name, val)
    if int(chunk) < 1:
        raise ValueError(f"chunk = {chunk} is invalid: need >= 1")
    if stepper not in STEPPERS:
        raise ValueError(f"stepper = {stepper!r} invalid; valid: {STEPPERS}")
    if jacobian not in ("coloured", "dense"):
        raise ValueError(f"jacobian = {jacobian!r} invalid; valid: 'coloured', 'dense'")
    if not isinstance(throw, bool):
        raise ValueError(f"throw = {throw!r} is invalid: it must be True or False")
    v = initial_state(model, tilt) if state0 is None else jnp.asarray(state0)
    out = [np.asarray(v)]
    steps = rej = 0
    h = float(dt0)
    t_start = time.perf_counter()
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=ts.size - 1, desc="flick", unit="save", leave=False)
    i = 0
    stop_time = float("nan")
    result = 0
    while i < ts.size - 1:
        seg = ts[i : min(i + int(chunk), ts.size - 1) + 1]
        ys, st = _integrate(
            model,
            jnp.asarray(seg[0]),
            v,
            jnp.asarray(seg[1:]),
            jnp.asarray(rtol),
            jnp.asarray(atol),
            jnp.asarray(h),
            jnp.asarray(dt_max),
            int(max_steps),
            stepper,
            jacobian,
            controller,
        )
        ys = np.asarray(ys)
        result = 1 if bool(st["hit_max_steps"]) else 0 if np.all(np.isfinite(ys)) else 2
        if result:
            if throw:
                raise RuntimeError(
                    f"flick.simulate: {SIMULATE_RESULTS[result]}, between t = {seg[0]:.3e} s "
                    f"and {seg[-1]:.3e} s"
                )
            break
        steps += int(st["accepted"])
        rej += int(st["rejected"])
        fired = [j for j, (t, y) in enumerate(zip(seg[1:], ys)) if stop(t, y)] if stop else []
        if fired:
            out.extend(ys[: fired[0] + 1])
            stop_time = float(seg[1 + fired[0]])
            break
        out.extend(ys)
        v = jnp.asarray(ys[-1])
        h = float(st["h_next"])
        i += seg.size - 1
        if bar is not None:
            bar.update(seg.size - 1)
    if bar is not None:
        bar.close()
    ys = np.stack(out)
    return FlickSolution(
        ts[: ys.shape[0]], ys, steps, rej, time.perf_counter() - t_start, stop_time, result
    )
