"""`jaxflick flex`: flexible vs rigid flagellum driven by the rigid swimmer (paper §III.B)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers):
    p = subparsers.add_parser(
        "flex",
        help="simulate the flexible flagellum for one k_H and render it with the rigid one",
        description=(
            "Run the rigid swimmer (jaxflick.swim) at stiffness parameter --k-h, then drive the "
            "base of the flexible Kirchhoff-rod flagellum (jaxflick.rod, centreline coupling) "
            "with its motion over half a precession period (capped by --max-revolutions), and "
            "print the endpoint displacement |r - r0| at s = L. With --movie, write an "
            "animation of the flexible (red) and rigid (grey) flagellum: .gif (Pillow) or .mp4 "
            "(needs ffmpeg). --analytic uses the analytic precessing base motion instead."
        ),
    )
    p.add_argument("--k-h", type=float, required=True, help="hook stiffness parameter k_H")
    p.add_argument("--movie", type=Path, default=None, help="output animation (.gif or .mp4)")
    p.add_argument("--segments", type=int, default=20, help="rod segments N (20)")
    p.add_argument(
        "--max-revolutions",
        type=float,
        default=5.0,
        help="cap on the simulated window, in flagellar revolutions (5)",
    )
    p.add_argument(
        "--transient",
        type=float,
        default=100.0,
        help="rigid-swimmer revolutions before the window (100)",
    )
    p.add_argument("--frames", type=int, default=60, help="movie frames (60)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="closed-form body + RFT flagellum resistance for the swimmer (fast)",
    )
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    import jax.numpy as jnp
    import numpy as np

    from .. import params, swim
    from .. import rod as R
    from ..reproduce.stability import build_swimmer

    if not (0 < args.k_h < 100):
        raise ValueError(f"--k-h = {args.k_h} invalid; must be in (0, 100)")
    if args.segments < 4:
        raise ValueError(f"--segments = {args.segments} invalid; must be >= 4")
    if args.frames < 2:
        raise ValueError(f"--frames = {args.frames} invalid; must be >= 2")
    if args.movie is not None and args.movie.suffix not in (".gif", ".mp4"):
        raise ValueError(f"--movie = {args.movie} invalid; the suffix must be .gif or .mp4")
    flag, fluid = params.Flagellum(), params.Fluid()
    sw, _ = build_swimmer(args.quick)
    t, xb, qb, half, t_rev, _ = swim.precessing_window(sw, args.k_h, args.transient)
    dur = min(half if np.isfinite(half) else 2 * t_rev, args.max_revolutions * t_rev)
    # the window (plus a 2-revolution margin) must lie inside the rigid trajectory, which
    # ends where the rigid tilt reaches the linear hook's limit (as the `flexible` stage)
    dur = min(dur, t[-1] - t[0] - 2 * t_rev)
    if dur <= 0:
        raise ValueError(
            f"--k-h = {args.k_h}: the rigid trajectory ({(t[-1] - t[0]) / t_rev:.1f} "
            "revolutions) is too short for a window; raise --transient"
        )
    i0 = max(0, min(int(np.searchsorted(t, t[-1] - dur - 2 * t_rev)), len(t) - 8))
    base = R.BaseMotion(t[i0:] - t[i0], xb[i0:], qb[i0:])
    rod = R.helix_rod(flag, args.segments)
    cp = R.centreline_coupling(rod, fluid.viscosity)
    ts = jnp.linspace(0.0, dur, args.frames)
    sol = R.simulate(rod, cp, base, ts)
    disp = np.asarray(R.endpoint_displacement(rod, base, sol))
    _, seg = R.arclength_change(sol)
    print(
        f"k_H = {args.k_h}: window {dur:.4e} s ({dur / t_rev:.2f} revolutions; half "
        f"precession period {half:.4e} s), |r - r0|(s = L) = {1e6 * disp[-1]:.4f} um, "
        f"max arclength change {100 * float(np.max(np.abs(seg))):.3f}%"
    )
    if args.movie is not None:
        from ..plots import write_movie

        rig = np.asarray(jnp.stack([R.rigid_state(rod, base, tt).x for tt in ts]))
        write_movie(args.movie, np.asarray(ts), np.asarray(sol.x), rig, title=f"k_H = {args.k_h}")
        print(f"wrote {args.movie}")
    return 0
