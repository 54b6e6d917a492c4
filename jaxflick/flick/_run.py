"""One flick run, end to end and cached: build the swimmer, integrate, analyse."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._cache import cached_arrays
from .._validate import check_range
from ..params import MOTOR_TORQUE_TYPICAL, CellBody, Flagellum, Fluid, Hook, Motor
from . import _analysis as A
from ._model import CONTACT_WIDTH, FlickSwimmer, flick_swimmer
from ._simulate import FlickSolution, simulate
from ._stiffness import ConstantStiffness, WindingStiffness

__all__ = ["RESOLUTIONS", "RUN_MOTOR", "RUN_STEPPERS", "FlickRun", "run_flick"]

#: (n_hook, n_flagellum, n_body) by name; "quick" is for tests and `--quick`; "small" is
#: the Floquet analysis' test resolution (6 hook segments: too coarse for a flick's contact;
#: 6 flagellum segments, about 1.5 per helical turn, do not resolve the helix: its
#: rigid-flagellum k_H* is 38% below the converged one); "helix" is the smallest that
#: resolves the helix for the Floquet analysis (its rigid-flagellum k_H* within 0.7% of the
#: "fine" one; benchmarks/results_flick_rigid_kh.md).
RESOLUTIONS = {
    "small": (6, 6, 60),
    "helix": (6, 30, 100),
    "quick": (20, 12, 100),
    "default": (20, 30, 200),
    "fine": (40, 40, 400),
}

#: `run_flick`'s default motor: the typical torque, constant up to 1700 Hz (the fastest
#: rotation measured in swimming V. alginolyticus, Magariyama et al. 1994) and zero at
#: twice that (an assumption; docs/references.md).
RUN_MOTOR = Motor(MOTOR_TORQUE_TYPICAL, knee_hz=1700.0, zero_hz=3400.0)


#: `run_flick`'s steppers (`simulate`'s, without its "baseline")
RUN_STEPPERS = ("reuse", "ros34pw2")


class FlickRun(NamedTuple):
    """One analysed run of the coupled swimmer (`run_flick`); angles in degrees.

    **Attributes:**
    - `model`: the `FlickSwimmer` simulated.
    - `ts`: (T,) saved times (s), ending at `stop_time` if the run stopped.
    - `ys`: (T, n_state) flat states (`unpack`).
    - `hook_angle`, `flagellum_angle`: (T,) hook and flagellum deflection from the body
      axis (`deflection`).
    - `reorientation`: (T,) angle turned by the body axis since t = 0.
    - `centre`, `axis`: (T, 3) body centre (m) and axis (lab).
    - `rod_x`: (T, N+1, 3) rod nodes (m, lab).
    - `k_h_t`: (T,) k_H of the hook at each saved time.
    - `motor_rate`: (T,) motor rate relative to the body (Hz).
    - `stop_time`: s, nan if the run stayed inside the model.
    - `flick_time`, `flick_reorientation`: first time the flagellum deflection reaches
      60 deg and the body's reorientation then (nan if never).
    - `num_steps`: accepted steps; `wall_time`: seconds of the computing run.
    - `resolution`: (n_hook, n_flagellum, n_body).
    """

    model: FlickSwimmer
    ts: np.ndarray
    ys: np.ndarray
    hook_angle: np.ndarray
    flagellum_angle: np.ndarray
    reorientation: np.ndarray
    centre: np.ndarray
    axis: np.ndarray
    rod_x: np.ndarray
    k_h_t: np.ndarray
    motor_rate: np.ndarray
    stop_time: float
    flick_time: float
    flick_reorientation: float
    num_steps: int
    wall_time: float
    resolution: tuple


def run_flick(
    k_h: float,
    *,
    duration: float = 10e-3,
    n_save: int = 41,
    motor: Motor | None = None,
    hook: Hook | None = None,
    wound_k_h: float | None = None,
    t_wind: float = 0.0,
    tau: float = 5e-3,
    body: CellBody | None = None,
    resolution: str | tuple = "default",
    tilt: float = 0.05,
    rtol: float = 1e-3,
    stepper: str = "reuse",
    contact_width: float = CONTACT_WIDTH,
    stop_when_invalid: bool = True,
    progress: bool = False,
    cache: bool = True,
) -> FlickRun:
    """Simulate a forward run from a slightly tilted hook and report the flick.

    **Arguments:** `k_h` (hook stiffness parameter EI / (|M_M| L_H) during the run, in
    (0, 100); sets the hook's EI = k_h |M_M| L_H), `duration` (s, (0, 1]), `n_save` (>= 3
    saved states), `motor` (`jaxflick.params.Motor`, default `RUN_MOTOR`; `Motor(torque)`
    without a law: constant torque at every speed, the paper's model; a forward run turns
    at ~1100 Hz, below the default knee), `hook` (`jaxflick.params.Hook`, default Table I:
    its length, radius and GJ / EI are used, its EI is set by `k_h`), `wound_k_h` (if
    given, the hook stiffens from `k_h` toward it, starting at `t_wind` with time constant
    `tau`: `WindingStiffness`),
    `body` (default Table I), `resolution` (a `RESOLUTIONS` name or (n_hook, n_flagellum,
    n_body)), `tilt` (initial hook deflection, rad), `rtol` (step control, rtol = atol, in
    (0, 0.1]: with ROS2, 1e-3 delays the k_H = 0.25 flick by ~10% against 1e-4, whose
    damping of the growing mode is smaller; benchmarks/results_flick_resolution.md),
    `stepper` ("reuse": ROS2, or "ros34pw2": the third-order W-method, fewer and costlier
    steps, its flick time converged at rtol 1e-3 already; `simulate`,
    benchmarks/results_flick_steps.md), `contact_width` (m, the steric penalty's rounded
    onset, `flick_swimmer`; 0: kinked), `stop_when_invalid` (end the run at the first saved
    state outside the model, `hook_contact`: a hook kinked tighter than its radius, or
    contacts pressed in by more than half the radii (clearance < 0.5, wall < 0.9) where the
    steric penalty no longer holds), `progress`, `cache` (on-disk, keyed by every argument).
    **Returns:** dict of arrays: `ts`, `hook_angle`, `flagellum_angle`, `reorientation`
    (deg), `centre`, `axis` (T, 3), `rod_x` (T, N+1, 3), `ys` (flat states), `k_h_t` (k_H at
    each saved time), `motor_rate` (Hz, relative to the body), `stop_time` (s, nan if
    the run stayed valid; the arrays end there), `flick_time` and
    `flick_reorientation` (first time the flagellum deflection reaches 60 deg and the body's
    reorientation then, nan if never), `num_steps`, `wall_time` (s, of the computing run),
    `resolution`.
    """
    check_range("k_h", k_h, high=100.0)
    check_range("duration", duration, high=1.0, unit="s")
    check_range("rtol", rtol, high=0.1)
    if stepper not in RUN_STEPPERS:
        raise ValueError(f"stepper = {stepper!r} invalid; valid: {RUN_STEPPERS}")
    if int(n_save) < 3:
        raise ValueError(f"n_save = {n_save} is invalid: need >= 3")
    motor = RUN_MOTOR if motor is None else motor
    if not isinstance(motor, Motor):
        raise ValueError(f"motor = {motor!r} is invalid: need a jaxflick.params.Motor")
    hook = Hook() if hook is None else hook
    if not isinstance(hook, Hook):
        raise ValueError(f"hook = {hook!r} is invalid: need a jaxflick.params.Hook")
    if wound_k_h is not None:
        check_range("wound_k_h", wound_k_h, high=100.0)
    if isinstance(resolution, str) and resolution not in RESOLUTIONS:
        raise ValueError(f"resolution = {resolution!r} invalid; valid: {sorted(RESOLUTIONS)}")
    res = RESOLUTIONS[resolution] if isinstance(resolution, str) else tuple(resolution)
    body = CellBody() if body is None else body
    lh = float(hook.length)
    torque = abs(float(motor.torque))
    ei = float(k_h) * torque * lh
    if wound_k_h is None:
        stiff = ConstantStiffness(ei)
    else:
        stiff = WindingStiffness(
            unwound=ei,
            wound=float(wound_k_h) * torque * lh,
            t_wind=t_wind,
            tau=tau,
        )
    model = flick_swimmer(
        body,
        Flagellum(),
        hook,
        Fluid(),
        motor=motor,
        hook_stiffness=stiff,
        n_hook=res[0],
        n_flagellum=res[1],
        n_body=res[2],
        contact_width=contact_width,
    )
    ts = np.linspace(0.0, float(duration), int(n_save))

    def compute():
        sol = simulate(
            model,
            ts,
            tilt=tilt,
            rtol=rtol,
            atol=rtol,
            stepper=stepper,
            chunk=2,
            stop=(lambda t, v: A.outside_model(model, v)) if stop_when_invalid else None,
            progress=progress,
        )
        return dict(
            ys=sol.ys,
            num_steps=np.asarray(sol.num_steps),
            wall_time=np.asarray(sol.wall_time),
            stop_time=np.asarray(sol.stop_time),
        )

    key = dict(
        k_h=float(k_h),
        duration=float(duration),
        n_save=int(n_save),
        motor_torque=float(motor.torque),
        motor_law=None if motor.knee_hz is None else [float(motor.knee_hz), float(motor.zero_hz)],
        hook=[float(hook.length), float(hook.radius), float(hook.GJ) / float(hook.EI)],
        stop_when_invalid=bool(stop_when_invalid),
        wound_k_h=None if wound_k_h is None else float(wound_k_h),
        t_wind=float(t_wind),
        tau=float(tau),
        body=[float(body.length), float(body.width)],
        resolution=list(res),
        tilt=float(tilt),
        rtol=float(rtol),
        stepper=stepper,
        contact_width=float(contact_width),
    )
    arr = cached_arrays("flick_run", key, compute, enabled=cache)
    ts = ts[: arr["ys"].shape[0]]
    sol = FlickSolution(
        ts, arr["ys"], int(arr["num_steps"]), 0, float(arr["wall_time"]), float(arr["stop_time"])
    )
    hook_angle, flag_angle = A.deflection(model, sol)
    centre, axis, rod_x = A.trajectory(model, sol)
    reo = A.axis_turn(axis)  # = A.reorientation, from the trajectory already computed
    flick_time, flick_reo = A.flick_event(ts, flag_angle, reo)
    return FlickRun(
        model=model,
        ts=ts,
        ys=arr["ys"],
        hook_angle=hook_angle,
        flagellum_angle=flag_angle,
        reorientation=reo,
        centre=centre,
        axis=axis,
        rod_x=rod_x,
        k_h_t=np.asarray([float(model.k_h(t)) for t in ts]),
        motor_rate=A.motor_rate(model, sol) / (2 * np.pi),
        stop_time=sol.stop_time,
        flick_time=flick_time,
        flick_reorientation=flick_reo,
        num_steps=int(arr["num_steps"]),
        wall_time=float(arr["wall_time"]),
        resolution=tuple(res),
    )
