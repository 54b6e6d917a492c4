"""The coupled swimmer's onset k_H** checked by direct time integration (jaxflick.flick).

    python benchmarks/flick_onset_direct.py [--k-star K] [--offset D] [--duration S]
        [--rtol R ...] [--floquet] [--resolution NH NF NB] [--tag NAME]

At k_H = k_star - offset and k_star + offset (k_star: `flick.critical_kh`'s onset at the small
resolution, benchmarks/results_flick_floquet_onset_small.md), `flick.simulate` (adaptive
ROS2 in time, error-controlled, the map's fixed psi steps not involved) runs the swimmer from
a 2.9 deg hook tilt for `--duration` seconds at each `--rtol`. At every section psi = 2 pi n
the hook's end tangent in the motor frame (`flick.section_hook_tangent`) is sampled, and the
leading multiplier of that sequence is fitted (`flick.run_multiplier`, a two-term recurrence,
after the first `--skip` revolutions; the fit on the second half of the sections beside it).
Growth rate > 0 below k_H** and < 0 above it is the acceptance of the onset; `--floquet` adds
`flick.floquet`'s leading multiplier at the same k_H (the default map) for the magnitude.
Writes results_flick_onset_direct[_TAG].md and .json.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

import jaxflick  # noqa: F401
from jaxflick import flick as F
from jaxflick.params import Motor

HERE = Path(__file__).resolve().parent


def _case(model, k_h, rtol, args):
    m = F.with_k_h(model, k_h)
    ts = np.arange(0.0, args.duration + 0.5 * args.save_every, args.save_every)
    t0 = time.perf_counter()
    sol = F.simulate(m, ts, tilt=args.tilt, rtol=rtol, atol=rtol, chunk=200)
    wall = time.perf_counter() - t0
    times, d3 = F.section_hook_tangent(m, sol)
    obs = d3[:, 1:]
    full = F.run_multiplier(times, obs, skip=args.skip)
    half = F.run_multiplier(times, obs, skip=max(args.skip, len(times) // 2))
    amp = np.degrees(np.linalg.norm(obs - obs[args.skip :].mean(0), axis=1))
    row = dict(
        k_h=k_h,
        rtol=rtol,
        steps=sol.num_steps,
        rejected=sol.num_rejected,
        wall=wall,
        sections=len(times),
        multiplier=[full.multiplier.real, full.multiplier.imag],
        abs=abs(full.multiplier),
        growth_rate=full.growth_rate,
        angle=full.angle,
        residual=full.residual,
        period=full.period,
        abs_second_half=abs(half.multiplier),
        growth_rate_second_half=half.growth_rate,
        times=times.tolist(),
        tangent_yz=obs.tolist(),
        amplitude_deg=amp.tolist(),
    )
    print(
        f"k_H {k_h:.4f} rtol {rtol:.0e}: {sol.num_steps} steps, {wall:.0f} s, |mu| "
        f"{row['abs']:.5f} ({row['abs_second_half']:.5f} 2nd half), growth "
        f"{full.growth_rate:+.2f}/s, angle {full.angle:.4f}, resid {full.residual:.1e}",
        flush=True,
    )
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k-star", type=float, default=0.3841)
    ap.add_argument("--offset", type=float, default=0.03)
    ap.add_argument("--duration", type=float, default=0.06)
    ap.add_argument("--save-every", type=float, default=1e-5)
    ap.add_argument("--tilt", type=float, default=0.05)
    ap.add_argument("--skip", type=int, default=15)
    ap.add_argument("--rtol", type=float, nargs="+", default=[1e-4, 1e-5])
    ap.add_argument("--floquet", action="store_true")
    ap.add_argument("--resolution", type=int, nargs=3, default=list(F.RESOLUTIONS["small"]))
    ap.add_argument("--tag", default="")
    args = ap.parse_args()
    nh, nf, nb = args.resolution
    model = F.flick_swimmer(motor=Motor(2000e-21), n_hook=nh, n_flagellum=nf, n_body=nb)
    load = os.getloadavg()[0]
    ks = [args.k_star - args.offset, args.k_star + args.offset]
    rows = [_case(model, k, r, args) for k in ks for r in args.rtol]
    floq = {}
    if args.floquet:
        for k in ks:
            t0 = time.perf_counter()
            fl = F.floquet(F.with_k_h(model, k))
            lead = complex(np.asarray(fl.multipliers)[0])
            floq[k] = dict(
                multiplier=[lead.real, lead.imag],
                abs=abs(lead),
                growth_rate=float(np.log(abs(lead)) / float(fl.orbit.period)),
                angle=abs(np.angle(lead)),
                wall=time.perf_counter() - t0,
            )
            print(f"floquet k_H {k:.4f}: {lead:.5f} |{abs(lead):.5f}|", flush=True)
    tag = f"_{args.tag}" if args.tag else ""
    cmd = (
        f"python benchmarks/flick_onset_direct.py --k-star {args.k_star} --offset {args.offset}"
        f" --duration {args.duration} --rtol {' '.join(f'{r:g}' for r in args.rtol)}"
        f"{' --floquet' if args.floquet else ''} --resolution {nh} {nf} {nb}"
    )
    lines = [
        "# The coupled swimmer's onset by direct time integration",
        "",
        f"`{cmd}`, 2 CPU cores, float64, load average {load:.1f} at the start. Resolution: "
        f"hook {nh}, flagellum {nf} segments, body {nb} points; constant motor torque "
        f"2000 pN nm, Table I geometry. Each run: `flick.simulate` from a {args.tilt} rad hook "
        f"tilt over {1e3 * args.duration:.0f} ms (states saved every "
        f"{1e6 * args.save_every:.0f} us; steps clipped to the save times, otherwise "
        "error-controlled at rtol = atol); the hook's end tangent in the motor frame at each "
        "section psi = 2 pi n (`flick.section_hook_tangent`); the leading multiplier mu of "
        "that sequence from the two-term recurrence fitted after the first "
        f"{args.skip} sections (`flick.run_multiplier`), and on the second half alone; growth "
        "rate = log|mu| / period. The onset k_H** = "
        f"{args.k_star} is `flick.critical_kh`'s (fixed-step map of 192 steps per revolution).",
        "",
        "| k_H | rtol | steps (rejected) | wall (s) | sections | mu (fit) | \\|mu\\| | "
        "\\|mu\\|, 2nd half | growth rate (1/s) | angle (rad/rev) | fit residual |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        mu = complex(*r["multiplier"])
        lines.append(
            f"| {r['k_h']:.4f} | {r['rtol']:.0e} | {r['steps']} ({r['rejected']}) | "
            f"{r['wall']:.0f} | {r['sections']} | {mu.real:.5f} {mu.imag:+.5f}i | "
            f"{r['abs']:.5f} | {r['abs_second_half']:.5f} | {r['growth_rate']:+.2f} | "
            f"{r['angle']:.4f} | {r['residual']:.1e} |"
        )
    if floq:
        lines += [
            "",
            "`flick.floquet` at the same k_H (default map, orbit by Newton-Krylov):",
            "",
            "| k_H | leading multiplier | \\|mu\\| | growth rate (1/s) | angle (rad/rev) | "
            "wall (s) |",
            "|---|---|---|---|---|---|",
        ]
        for k, f in floq.items():
            mu = complex(*f["multiplier"])
            lines.append(
                f"| {k:.4f} | {mu.real:.5f} {mu.imag:+.5f}i | {f['abs']:.5f} | "
                f"{f['growth_rate']:+.2f} | {f['angle']:.4f} | {f['wall']:.0f} |"
            )
    (HERE / f"results_flick_onset_direct{tag}.md").write_text("\n".join(lines) + "\n")
    (HERE / f"results_flick_onset_direct{tag}.json").write_text(
        json.dumps(dict(command=cmd, runs=rows, floquet={f"{k:.6f}": v for k, v in floq.items()}))
    )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
