"""One flick run, end to end and cached: build the swimmer, integrate, analyse."""

from __future__ import annotations

import numpy as np

from .._cache import cached_arrays
from .._validate import check_range
from ..params import CellBody, Flagellum, Fluid, Hook
from . import _analysis as A
from ._dynamics import FlickSolution, simulate
from ._model import flick_swimmer
from ._stiffness import ConstantStiffness, WindingStiffness

__all__ = ["RESOLUTIONS", "run_flick"]

#: (n_hook, n_flagellum, n_body) by name; "quick" is for tests and `--quick`.
RESOLUTIONS = {"quick": (20, 12, 100), "default": (20, 30, 200), "fine": (40, 40, 400)}


def run_flick(
    k_h: float,
    *,
    duration: float = 10e-3,
    n_save: int = 41,
    motor_torque: float = 2000e-21,
    motor_knee_hz: float | None = 1700.0,
    motor_zero_hz: float | None = 3400.0,
    wound_k_h: float | None = None,
    t_wind: float = 0.0,
    tau: float = 5e-3,
    body: CellBody | None = None,
    resolution: str | tuple = "default",
    tilt: float = 0.05,
    rtol: float = 1e-3,
    stop_when_invalid: bool = True,
    progress: bool = False,
    cache: bool = True,
) -> dict:
    """Simulate a forward run from a slightly tilted hook and report the flick.

    **Arguments:** `k_h` (hook stiffness parameter EI / (M_M L_H) during the run, in (0, 100);
    sets EI = k_h M_M L_H), `duration` (s, (0, 1]), `n_save` (>= 3 saved states),
    `motor_torque` (N m), `motor_knee_hz`, `motor_zero_hz` (the motor's torque-speed law:
    constant torque up to the knee, zero at the zero-torque rate, in revolutions per second
    relative to the body; default knee 1700 Hz, the fastest rotation measured in swimming
    V. alginolyticus (Magariyama et al. 1994), and zero torque at twice that, our
    assumption; None, None: constant torque at every speed, the paper's model; a forward
    run turns at ~1100 Hz, below the knee), `wound_k_h` (if given, the hook stiffens from
    `k_h` toward it, starting at `t_wind` with time constant `tau`: `WindingStiffness`),
    `body` (default Table I), `resolution` (a `RESOLUTIONS` name or (n_hook, n_flagellum,
    n_body)), `tilt` (initial hook deflection, rad), `rtol` (step control),
    `stop_when_invalid` (end the run at the first saved state outside the model,
    `hook_contact`: a hook kinked tighter than its radius, or contacts pressed in by more
    than half the radii (clearance < 0.5, wall < 0.9) where the steric penalty no longer
    holds), `progress`, `cache` (on-disk, keyed by every argument).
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
    if int(n_save) < 3:
        raise ValueError(f"n_save = {n_save} is invalid: need >= 3")
    if (motor_knee_hz is None) != (motor_zero_hz is None):
        raise ValueError("motor_knee_hz and motor_zero_hz: give both or neither")
    if wound_k_h is not None:
        check_range("wound_k_h", wound_k_h, high=100.0)
    if isinstance(resolution, str) and resolution not in RESOLUTIONS:
        raise ValueError(f"resolution = {resolution!r} invalid; valid: {sorted(RESOLUTIONS)}")
    res = RESOLUTIONS[resolution] if isinstance(resolution, str) else tuple(resolution)
    body = CellBody() if body is None else body
    hook = Hook()
    lh = float(hook.length)
    ei = float(k_h) * abs(float(motor_torque)) * lh
    if wound_k_h is None:
        stiff = ConstantStiffness(ei)
    else:
        stiff = WindingStiffness(
            unwound=ei,
            wound=float(wound_k_h) * abs(float(motor_torque)) * lh,
            t_wind=t_wind,
            tau=tau,
        )
    model = flick_swimmer(
        body,
        Flagellum(),
        hook,
        Fluid(),
        motor_torque=motor_torque,
        motor_knee=None if motor_knee_hz is None else 2 * np.pi * float(motor_knee_hz),
        motor_zero_speed=None if motor_zero_hz is None else 2 * np.pi * float(motor_zero_hz),
        hook_stiffness=stiff,
        n_hook=res[0],
        n_flagellum=res[1],
        n_body=res[2],
    )
    ts = np.linspace(0.0, float(duration), int(n_save))

    def invalid(t, v):
        curvature, clearance, wall = A.hook_contact(model, v)
        return curvature < 1.0 or clearance < 0.5 or wall < 0.9

    def compute():
        sol = simulate(
            model,
            ts,
            tilt=tilt,
            rtol=rtol,
            atol=rtol,
            chunk=2,
            stop=invalid if stop_when_invalid else None,
            progress=progress,
        )
        return dict(
            ys=sol.ys,
            num_steps=np.asarray(sol.num_steps),
            wall_time=np.asarray(sol.wall_time),
            stop_time=np.asarray(sol.stop_time),
        )

    key = dict(
        version=3,
        k_h=float(k_h),
        duration=float(duration),
        n_save=int(n_save),
        motor_torque=float(motor_torque),
        motor_law=None if motor_knee_hz is None else [float(motor_knee_hz), float(motor_zero_hz)],
        stop_when_invalid=bool(stop_when_invalid),
        wound_k_h=None if wound_k_h is None else float(wound_k_h),
        t_wind=float(t_wind),
        tau=float(tau),
        body=[float(body.length), float(body.width)],
        resolution=list(res),
        tilt=float(tilt),
        rtol=float(rtol),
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
    return dict(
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
        resolution=res,
    )
