"""`jaxflick stability`: critical hook stiffness k_H*, Floquet multipliers and sensitivities."""

from __future__ import annotations

import argparse


def register(subparsers):
    p = subparsers.add_parser(
        "stability",
        help="critical hook stiffness k_H* of the rigid-flagellum swimmer (paper Fig 3)",
        description=(
            "Find the periodic orbit of the flagellum axis as a fixed point of the "
            "once-per-revolution Poincare map, its Floquet multipliers, and the critical "
            "stiffness k_H* = EI/(|M_M| L_H) where a complex pair of multipliers leaves the "
            "unit circle (paper §III.A; the paper reports ~0.552 for the mean geometry). "
            "Prints k_H*, the multipliers at and on both sides of it, and the logarithmic "
            "sensitivities d ln k_H*/d ln p to the body and helix geometry (autodiff through "
            "the closed-form spheroid + resistive-force-theory matrices by default, or through "
            "the regularized-Stokeslet assembly with --sensitivities stokeslet)."
        ),
    )
    p.add_argument(
        "--resistance",
        choices=("stokeslet", "closed-form"),
        default="stokeslet",
        help="resistance matrices: regularized Stokeslets (default; cached on disk, first "
        "run takes about a minute) or closed-form spheroid + RFT helix",
    )
    p.add_argument(
        "--hook",
        choices=("ours", "paper", "tangent", "exact"),
        default="ours",
        help="hook model: our linear fit (default), Eq A1, the m->0 tangent, or the exact map",
    )
    p.add_argument("--body-length", type=float, default=3.2, help="cell body length 2a (um)")
    p.add_argument("--body-width", type=float, default=1.2, help="cell body width 2b (um)")
    p.add_argument("--probe", type=float, default=0.05, help="relative offset for side multipliers")
    p.add_argument(
        "--no-sensitivities", action="store_true", help="skip the geometric sensitivities"
    )
    p.add_argument(
        "--sensitivities",
        choices=("closed-form", "stokeslet"),
        default="closed-form",
        help="matrices the sensitivities are differentiated through: closed-form spheroid + "
        "RFT (default, about a minute) or the regularized-Stokeslet assembly at the default "
        "resolution (stability.kh_sensitivities_stokeslet; several minutes on 2 cores)",
    )
    p.set_defaults(func=_main)


def _hook(name):
    from .. import swim

    return swim.ExactHook() if name == "exact" else swim.LinearHook(name)


def _fmt(z):
    z = complex(z)
    return f"{z.real:+.6f}{z.imag:+.6f}j (|.| = {abs(z):.6f})"


def _main(args: argparse.Namespace) -> int:
    from .. import params, stability, swim

    if args.body_width > args.body_length:
        raise ValueError(
            f"--body-width = {args.body_width} um exceeds --body-length = {args.body_length} um"
        )
    body = params.CellBody(length=args.body_length * 1e-6, width=args.body_width * 1e-6)
    kw = (
        {"body_method": "spheroid", "flagellum_method": "rft"}
        if args.resistance == "closed-form"
        else {}
    )
    sw = swim.Swimmer.from_params(body, params.Flagellum(), params.Fluid(), _hook(args.hook), **kw)
    res = stability.critical_kh(sw, probe=args.probe)
    print(f"resistance: {args.resistance}; hook model: {args.hook}")
    print(
        f"k_H* = {float(res.k_h):.6f}  (paper: ~0.552 for the mean geometry; "
        f"{int(res.newton_steps)} Newton steps)"
    )
    print(f"1/k_H* = {1 / float(res.k_h):.6f}")
    print("multipliers at k_H*:             " + ", ".join(map(_fmt, res.multipliers)))
    lo, hi = 1 - args.probe, 1 + args.probe
    print(
        f"multipliers at {lo:.2f} k_H* (unstable): " + ", ".join(map(_fmt, res.multipliers_below))
    )
    print(
        f"multipliers at {hi:.2f} k_H* (stable):   " + ", ".join(map(_fmt, res.multipliers_above))
    )
    print(f"complex pair crossing (Neimark-Sacker): {bool(res.complex_pair)}")
    if not args.no_sensitivities and args.sensitivities == "stokeslet":
        geo = {"body_length": float(body.length), "body_width": float(body.width)}
        k0, sens = stability.kh_sensitivities_stokeslet(geo, hook_model=_hook(args.hook))
        print(f"sensitivities d ln k_H*/d ln p (regularized Stokeslets, k_H* = {k0:.6f}):")
        for name, v in sens.items():
            print(f"  {name:16s} {v:+.5f}")
    elif not args.no_sensitivities:
        build, table1 = stability.geometry_builder(_hook(args.hook))
        table1.update(body_length=float(body.length), body_width=float(body.width))
        k0, sens = stability.kh_sensitivities(build, table1)
        print(f"sensitivities d ln k_H*/d ln p (closed-form + RFT matrices, k_H* = {k0:.6f}):")
        for name, v in sens.items():
            print(f"  {name:16s} {v:+.5f}")
    return 0
