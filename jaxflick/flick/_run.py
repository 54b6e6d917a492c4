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
    wound_k_h: float | None = None,
    t_wind: float = 0.0,
    tau: float = 5e-3,
    body: CellBody | None = None,
    resolution: str | tuple = "default",
    tilt: float = 0.05,
    rtol: float = 1e-3,
    progress: bool = False,
    cache: bool = True,
) -> dict:
    """Simulate a forward run from a slightly tilted hook and report the flick.

    **Arguments:** `k_h` (hook stiffness parameter EI / (M_M L_H) during the run, in (0, 100);
    sets EI = k_h M_M L_H), `duration` (s, (0, 1]), `n_save` (>= 3 saved states),
    `motor_torque` (N m), `wound_k_h` (if given, the hook stiffens from `k_h` toward it,
    starting at `t_wind` with time constant `tau`: `WindingStiffness`), `body` (default Table
    I), `resolution` (a `RESOLUTIONS` name or (n_hook, n_flagellum, n_body)), `tilt` (initial
    hook deflection, rad), `rtol` (step control), `progress`, `cache` (on-disk, keyed by
    every argument).
    **Returns:** dict of arrays: `ts`, `hook_angle`, `flagellum_angle`, `reorientation`
    (deg), `centre`, `axis` (T, 3), `rod_x` (T, N+1, 3), `ys` (flat states), `k_h_t` (k_H at
    each saved time), `num_steps`, `wall_time` (s, of the computing run), `resolution`.
    """
    check_range("k_h", k_h, high=100.0)
    check_range("duration", duration, high=1.0, unit="s")
    if int(n_save) < 3:
        raise ValueError(f"n_save = {n_save} is invalid: need >= 3")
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
        hook_stiffness=stiff,
        n_hook=res[0],
        n_flagellum=res[1],
        n_body=res[2],
    )
    ts = np.linspace(0.0, float(duration), int(n_save))

    def compute():
        sol = simulate(model, ts, tilt=tilt, rtol=rtol, atol=rtol, progress=progress)
        return dict(
            ys=sol.ys,
            num_steps=np.asarray(sol.num_steps),
            wall_time=np.asarray(sol.wall_time),
        )

    key = dict(
        version=1,
        k_h=float(k_h),
        duration=float(duration),
        n_save=int(n_save),
        motor_torque=float(motor_torque),
        wound_k_h=None if wound_k_h is None else float(wound_k_h),
        t_wind=float(t_wind),
        tau=float(tau),
        body=[float(body.length), float(body.width)],
        resolution=list(res),
        tilt=float(tilt),
        rtol=float(rtol),
    )
    arr = cached_arrays("flick_run", key, compute, enabled=cache)
    sol = FlickSolution(ts, arr["ys"], int(arr["num_steps"]), 0, float(arr["wall_time"]))
    hook_angle, flag_angle = A.deflection(model, sol)
    centre, axis, rod_x = A.trajectory(model, sol)
    return dict(
        model=model,
        ts=ts,
        ys=arr["ys"],
        hook_angle=hook_angle,
        flagellum_angle=flag_angle,
        reorientation=A.reorientation(model, sol),
        centre=centre,
        axis=axis,
        rod_x=rod_x,
        k_h_t=np.asarray([float(model.k_h(t)) for t in ts]),
        num_steps=int(arr["num_steps"]),
        wall_time=float(arr["wall_time"]),
        resolution=res,
    )
