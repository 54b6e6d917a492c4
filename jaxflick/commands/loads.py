"""`jaxflick loads --speed U`: hook force and torque of the mean geometry from both models."""

from __future__ import annotations

import argparse


def register(subparsers):
    p = subparsers.add_parser(
        "loads",
        help="hook force F_x and motor torque M_x of a forward run at a swimming speed",
        description=(
            "Print the axial hook force F_x (pN) and torque M_x (pN nm) for the Table I mean "
            "geometry swimming forward at --speed (um/s), from the regularized-Stokeslet free "
            "swimmer (body + rigid flagellum with full hydrodynamic interaction, paper §I.A) "
            "and from the 1D resistive-force model of Son et al. (Gray-Hancock and Lighthill "
            "coefficients). Body and flagellum sizes can be changed; the first run computes "
            "and caches the Stokeslet solution (about 10-30 s)."
        ),
    )
    p.add_argument("--speed", type=float, required=True, help="swimming speed in um/s (> 0)")
    p.add_argument("--body-length", type=float, default=3.2, help="cell body 2a in um (3.2)")
    p.add_argument("--body-width", type=float, default=1.2, help="cell body 2b in um (1.2)")
    p.add_argument(
        "--flagellum-length", type=float, default=4.59, help="flagellum contour length in um (4.59)"
    )
    p.add_argument("--viscosity", type=float, default=1e-3, help="viscosity in Pa s (1e-3)")
    p.add_argument(
        "--phases", type=int, default=1, help="average over this many flagellar spin phases (1)"
    )
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    import numpy as np

    from .. import rft, stokes
    from ..params import CellBody, Flagellum, Fluid

    if not args.speed > 0:
        raise ValueError(f"--speed = {args.speed!r} um/s is invalid: it must be > 0")
    if args.phases < 1:
        raise ValueError(f"--phases = {args.phases} is invalid: it must be >= 1")
    body = CellBody(length=args.body_length * 1e-6, width=args.body_width * 1e-6)
    flag = Flagellum(length=args.flagellum_length * 1e-6)
    fluid = Fluid(viscosity=args.viscosity)
    u = args.speed * 1e-6
    phases = tuple(2 * np.pi * np.arange(args.phases) / args.phases)
    ours = stokes.loads_at_speed(body, flag, fluid, u, phases=phases)
    print(
        f"forward run at {args.speed:g} um/s, body {args.body_length:g} x {args.body_width:g} "
        f"um, flagellum L = {args.flagellum_length:g} um, viscosity {args.viscosity:g} Pa s"
    )
    print(f"{'model':<28}{'F_x (pN)':>10}{'M_x (pN nm)':>14}{'rotation (Hz)':>15}")
    print(
        f"{'regularized Stokeslets':<28}{float(ours.F_x) * 1e12:>10.3f}"
        f"{float(ours.M_x) * 1e21:>14.1f}{float(ours.omega) / (2 * np.pi):>15.1f}"
    )
    for coef in ("gray-hancock", "lighthill"):
        r = rft.loads_at_speed(body, flag, fluid, u, coef)
        print(
            f"{'1D model (' + coef + ')':<28}{float(r.F_x) * 1e12:>10.3f}"
            f"{float(r.M_x) * 1e21:>14.1f}{float(r.omega) / (2 * np.pi):>15.1f}"
        )
    print("rotation: Stokeslet = flagellum relative to body; 1D = flagellum in the lab frame")
    return 0
