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
    p.add_argument("--k-h", type=float, default=None, help="k_H = EI/(M_M L_H), in (0, 100)")
    p.add_argument(
        "--floquet",
        action="store_true",
        help="instead of a run: the forward run's periodic orbit at --k-h (Newton-Krylov on "
        "the once-per-revolution return map) and its leading Floquet multipliers (Arnoldi); "
        "with --onset LO HI, the onset k_H** where the leading multiplier crosses the unit "
        "circle. Constant motor torque (--motor-torque); one analysis takes minutes at the "
        "small resolution",
    )
    p.add_argument(
        "--onset",
        type=float,
        nargs=2,
        metavar=("LO", "HI"),
        default=None,
        help="with --floquet: find k_H** in (LO, HI) (soft end unstable, stiff end stable)",
    )
    p.add_argument(
        "--steps-per-revolution",
        type=int,
        default=None,
        help="with --floquet: time steps of the return map per revolution (a multiple of 8; "
        "default 192)",
    )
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
        "--rtol",
        type=float,
        default=1e-3,
        help="step control (rtol = atol, in (0, 0.1]; 1e-3): with the default ROS2 a tighter "
        "one damps the growing mode less, so the flick comes earlier (about 10%% at 1e-4 for "
        "k_H = 0.25); --stepper ros34pw2 gives the converged flick time already at 1e-3",
    )
    p.add_argument(
        "--stepper",
        choices=("reuse", "ros34pw2"),
        default="reuse",
        help="time stepper: reuse (ROS2, second order; default) or ros34pw2 (third-order "
        "W-method: fewer, costlier steps; the converged k_H = 0.25 flick at rtol 1e-3 in about "
        "half the time ROS2 needs at its converged 1e-4)",
    )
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
        choices=("small", "helix", "quick", "default", "fine"),
        default=None,
        help="(hook, flagellum, body) points: small 6/6/60 (its flagellum does not resolve "
        "the helix), helix 6/30/100, quick 20/12/100, default 20/30/200, fine 40/40/400 "
        "(default: default; with --floquet: small)",
    )
    p.add_argument("--movie", type=Path, default=None, help="write an animation (.gif/.mp4)")
    p.add_argument("--json", type=Path, default=None, help="write the time series as JSON")
    p.add_argument("--no-cache", action="store_true", help="recompute even if cached")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    import numpy as np

    from .._io import finite_or_none
    from ..flick import run_flick
    from ..params import Motor

    if args.floquet:
        return _floquet_main(args)
    if args.onset is not None or args.steps_per_revolution is not None:
        raise ValueError("--onset and --steps-per-revolution need --floquet")
    if args.k_h is None:
        raise ValueError("--k-h is required (the hook stiffness of the run)")
    if args.resolution is None:
        args.resolution = "default"
    if args.frames < 3:
        raise ValueError(f"--frames = {args.frames} invalid; must be >= 3")
    if args.movie is not None and args.movie.suffix not in (".gif", ".mp4"):
        raise ValueError(f"--movie = {args.movie} invalid; the suffix must be .gif or .mp4")
    body = _body(args)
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
        rtol=args.rtol,
        stepper=args.stepper,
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


def _body(args):
    from ..params import CellBody

    body = CellBody()
    if args.body_length is None and args.body_width is None:
        return body
    return CellBody(
        length=body.length if args.body_length is None else args.body_length * 1e-6,
        width=body.width if args.body_width is None else args.body_width * 1e-6,
    )


def _floquet_main(args: argparse.Namespace) -> int:
    """`--floquet`: orbit and multipliers at --k-h, or k_H** with --onset."""
    import numpy as np

    from ..flick import (
        DEFAULT_PIECES,
        DEFAULT_STEPS,
        RESOLUTIONS,
        critical_kh,
        flick_swimmer,
        floquet,
        with_k_h,
    )
    from ..params import Motor

    spr = args.steps_per_revolution
    spr = DEFAULT_STEPS * DEFAULT_PIECES if spr is None else spr
    if spr < 4 * DEFAULT_PIECES or spr % DEFAULT_PIECES:
        raise ValueError(
            f"--steps-per-revolution = {spr} invalid; a multiple of {DEFAULT_PIECES}, "
            f">= {4 * DEFAULT_PIECES}"
        )
    if (args.onset is None) == (args.k_h is None):
        raise ValueError("--floquet needs exactly one of --k-h K or --onset LO HI")
    n_hook, n_flag, n_body = RESOLUTIONS[args.resolution or "small"]
    model = flick_swimmer(
        _body(args),
        motor=Motor(args.motor_torque * 1e-21),
        n_hook=n_hook,
        n_flagellum=n_flag,
        n_body=n_body,
    )
    steps = dict(n_steps=spr // DEFAULT_PIECES, pieces=DEFAULT_PIECES)
    res = f"resolution {n_hook}/{n_flag}/{n_body} (hook/flagellum/body), {spr} steps/revolution"
    if args.onset is not None:
        r = critical_kh(model, k_range=tuple(args.onset), progress=True, **steps)
        print(
            f"k_H** = {float(r.k_h):.4f} ({res}); {int(r.iterations)} iterations, "
            f"{int(r.analyses)} Floquet analyses, {int(r.jvps)} JVPs of the return map"
        )
        print(
            f"critical multiplier {complex(r.multipliers[0]):.5f}: "
            f"{'complex pair (Neimark-Sacker)' if bool(r.complex_pair) else 'real'}, "
            f"{float(r.frequency):.1f} Hz relative to the orbit, period "
            f"{1e3 * float(r.period):.4f} ms"
        )
        print(
            "leading |multiplier| below / above: "
            f"{abs(complex(r.multipliers_below[0])):.5f} / "
            f"{abs(complex(r.multipliers_above[0])):.5f}"
        )
        return 0
    fl = floquet(with_k_h(model, args.k_h), **steps)
    o = fl.orbit
    print(
        f"k_H = {args.k_h} ({res}): orbit residual {float(o.residual):.2e} after "
        f"{int(o.newton_steps)} Newton steps ({int(o.jvps)} JVPs), period "
        f"{1e3 * float(o.period):.4f} ms; {int(fl.krylov_steps)} Arnoldi steps"
    )
    print("leading Floquet multipliers (|.|, Ritz residual):")
    for z, e in zip(np.asarray(fl.multipliers), np.asarray(fl.ritz_residuals)):
        print(f"  {complex(z):+.6f}  |{abs(complex(z)):.6f}|  {float(e):.1e}")
    verdict = "unstable (a flick grows)" if float(fl.spectral_radius) > 1 else "stable"
    print(f"spectral radius {float(fl.spectral_radius):.6f}: the forward run is {verdict}")
    return 0
