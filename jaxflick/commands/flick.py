"""`jaxflick flick`: simulate one flick with the coupled body + flexible hook + flagellum."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(subparsers):
    p = subparsers.add_parser(
        "flick",
        help="simulate a forward run / flick: free body, flexible hook and flagellum",
        description=(
            "Simulate the coupled swimmer (rigid ellipsoidal body with surface Stokeslets, "
            "hook as a Kirchhoff rod, flexible flagellum, full hydrodynamic interaction, "
            "force- and torque-free, motor with a torque-speed law, steric contact) from a "
            "tilted hook, and report the flagellum deflection, the flick (>= 60 deg) and the "
            "cell's reorientation. Below the critical k_H the hook deflection grows into a "
            "flick. The run ends early where the rod leaves the model's validity. Results are "
            "cached on disk."
        ),
    )
    p.add_argument("--k-h", type=float, required=True, help="k_H = EI/(M_M L_H), in (0, 100)")
    p.add_argument(
        "--wound-k-h",
        type=float,
        default=None,
        help="stiffen the hook toward this k_H (winding, EI_u -> EI_w); default: constant",
    )
    p.add_argument("--t-wind", type=float, default=0.0, help="winding starts at (ms; 0)")
    p.add_argument("--tau", type=float, default=5.0, help="winding time constant (ms; 5)")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time (ms; 10)")
    p.add_argument("--frames", type=int, default=41, help="saved states (>= 3; 41)")
    p.add_argument(
        "--motor-torque",
        type=float,
        default=2000.0,
        help="motor torque (pN nm; > 0 a forward run, params.Motor's convention; 2000)",
    )
    p.add_argument(
        "--motor-knee-hz",
        type=float,
        default=1700.0,
        help="motor rate (Hz) up to which the torque is constant (1700)",
    )
    p.add_argument(
        "--motor-zero-hz",
        type=float,
        default=3400.0,
        help="motor rate (Hz) of zero torque (3400)",
    )
    p.add_argument(
        "--constant-torque",
        action="store_true",
        help="constant motor torque at every speed (the paper's motor; no torque-speed law)",
    )
    p.add_argument(
        "--tilt", type=float, default=0.05, help="initial hook deflection (rad, [0, pi/2]; 0.05)"
    )
    p.add_argument("--body-length", type=float, default=None, help="body length (um; Table I)")
    p.add_argument("--body-width", type=float, default=None, help="body width (um; Table I)")
    p.add_argument(
        "--resolution",
        choices=("quick", "default", "fine"),
        default="default",
        help="(hook, flagellum, body) points: quick 20/12/100, default 20/30/200, fine 40/40/400",
    )
    p.add_argument("--movie", type=Path, default=None, help="write an animation (.gif/.mp4)")
    p.add_argument("--json", type=Path, default=None, help="write the time series as JSON")
    p.add_argument("--no-cache", action="store_true", help="recompute even if cached")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    import numpy as np

    from .._io import finite_or_none
    from ..flick import run_flick
    from ..params import CellBody, Motor

    if args.frames < 3:
        raise ValueError(f"--frames = {args.frames} invalid; must be >= 3")
    if args.movie is not None and args.movie.suffix not in (".gif", ".mp4"):
        raise ValueError(f"--movie = {args.movie} invalid; the suffix must be .gif or .mp4")
    body = CellBody()
    if args.body_length is not None or args.body_width is not None:
        body = CellBody(
            length=body.length if args.body_length is None else args.body_length * 1e-6,
            width=body.width if args.body_width is None else args.body_width * 1e-6,
        )
    torque = args.motor_torque * 1e-21
    if args.constant_torque:
        motor = Motor(torque)
    else:
        motor = Motor(torque, knee_hz=args.motor_knee_hz, zero_hz=args.motor_zero_hz)
    r = run_flick(
        args.k_h,
        duration=args.duration * 1e-3,
        n_save=args.frames,
        motor=motor,
        tilt=args.tilt,
        wound_k_h=args.wound_k_h,
        t_wind=args.t_wind * 1e-3,
        tau=args.tau * 1e-3,
        body=body,
        resolution=args.resolution,
        progress=True,
        cache=not args.no_cache,
    )
    fa, ro = r.flagellum_angle, r.reorientation
    t_end = float(r.ts[-1])
    if np.isfinite(r.flick_time):
        flick = (
            f"flick (>= 60 deg) at {1e3 * r.flick_time:.2f} ms, reorientation then "
            f"{r.flick_reorientation:.1f} deg"
        )
    else:
        flick = "no flick (>= 60 deg)"
    print(
        f"k_H = {args.k_h}: max flagellum deflection {np.max(fa):.1f} deg "
        f"(hook {np.max(r.hook_angle):.1f} deg), cell reorientation {ro[-1]:.1f} deg after "
        f"{1e3 * t_end:.2f} ms; {flick}; motor up to {np.max(np.abs(r.motor_rate)):.0f} Hz"
        f"; {r.num_steps} steps, {r.wall_time:.0f} s"
    )
    if np.isfinite(r.stop_time):
        print(
            f"the run ended at {1e3 * r.stop_time:.2f} ms of {args.duration:.2f}: the rod "
            "left the model's validity there (a kink or a contact the penalty did not hold)"
        )
    if args.json is not None:
        args.json.write_text(
            json.dumps(
                {
                    "k_h": args.k_h,
                    "t_s": r.ts.tolist(),
                    "flagellum_deflection_deg": fa.tolist(),
                    "hook_deflection_deg": r.hook_angle.tolist(),
                    "reorientation_deg": ro.tolist(),
                    "motor_rate_hz": r.motor_rate.tolist(),
                    "flick_time_s": finite_or_none(r.flick_time),
                    "stop_time_s": finite_or_none(r.stop_time),
                    "body_centre_m": r.centre.tolist(),
                },
                indent=1,
            )
        )
        print(f"wrote {args.json}")
    if args.movie is not None:
        from ..plots import write_run_movie

        write_run_movie(args.movie, r, title=f"k_H = {args.k_h}")
        print(f"wrote {args.movie}")
    return 0
