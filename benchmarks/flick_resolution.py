"""Resolution study of the flick itself (jaxflick.flick.run_flick).

    python benchmarks/flick_resolution.py [--resolution NH NF NB ...] [--rtol R]
                                          [--stepper reuse|ros34pw2] [--contact-width NM]
    python benchmarks/flick_resolution.py --report

The flick of the `flick` stage (k_H = 0.25 from a 17 deg hook tilt, 15 ms, the default
torque-speed motor, saved every 0.1 ms; each run ends at its duration or where the rod
leaves the model) at each resolution (hook segments, flagellum segments, body points): the
flick time (the flagellum deflection first at 60 deg, interpolated between saved states),
the largest hook and flagellum deflections, and the body's reorientation at the flick.
Default resolutions: the quick one (20/12/100), then one change at a time from the default
(20/30/200): flagellum 12/30/60, body 100/200/400, hook 20/40 (80 on request). The change
of each number is given against the next finer resolution of the same family, and with
runs at a second `--rtol` (merged from the .json), against the tighter step control, and with
runs of the third-order stepper (`--stepper ros34pw2`), against ROS2 at the same rtol, and
with the steric penalty's onset rounded (`--contact-width`, nm; default `flick.CONTACT_WIDTH`)
against kinked (0) at the same resolution, rtol and stepper. Writes
results_flick_resolution.json after every run, results_flick_resolution.md at the end, and
`--save-quick` (ts, ys of the quick run: the contact profile's input,
`benchmarks/flick.py --profile --contact`).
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

HERE = Path(__file__).resolve().parent
K_H, TILT, DURATION, DT_SAVE = 0.25, 0.3, 15e-3, 1e-4
DEFAULT = ((20, 12, 100), (20, 30, 200), (20, 12, 200), (20, 30, 100), (40, 30, 200),
           (20, 60, 200), (20, 30, 400))  # fmt: skip
#: (family, coarse, fine) pairs whose change is tabulated
PAIRS = (
    ("flagellum", (20, 12, 200), (20, 30, 200)),
    ("flagellum", (20, 30, 200), (20, 60, 200)),
    ("body", (20, 30, 100), (20, 30, 200)),
    ("body", (20, 30, 200), (20, 30, 400)),
    ("hook", (20, 30, 200), (40, 30, 200)),
    ("hook", (40, 30, 200), (80, 30, 200)),
    ("quick -> default", (20, 12, 100), (20, 30, 200)),
)
NAMES = {"reuse": "ROS2", "ros34pw2": "ROS34PW2"}
METRICS = (
    ("flick_time_ms", "flick time (ms)"),
    ("max_hook_deg", "largest hook deflection (deg)"),
    ("max_flagellum_deg", "largest flagellum deflection (deg)"),
    ("reorientation_deg", "reorientation at the flick (deg)"),
)


def crossing(ts, y, level):
    """First time y reaches `level`, linear between saved states; nan if never."""
    hit = np.flatnonzero(np.asarray(y) >= level)
    if hit.size == 0:
        return np.nan
    i = int(hit[0])
    if i == 0:
        return float(ts[0])
    f = (level - y[i - 1]) / (y[i] - y[i - 1])
    return float(ts[i - 1] + f * (ts[i] - ts[i - 1]))


def one(res, rtol, save, stepper="reuse", width_nm=F.CONTACT_WIDTH * 1e9):
    t0 = time.perf_counter()
    r = F.run_flick(
        K_H,
        duration=DURATION,
        n_save=1 + round(DURATION / DT_SAVE),
        resolution=res,
        tilt=TILT,
        rtol=rtol,
        stepper=stepper,
        contact_width=width_nm / 1e9,  # nm -> m (/ 1e9 keeps 0.2 nm == CONTACT_WIDTH)
        progress=True,
    )
    t_flick = crossing(r.ts, r.flagellum_angle, 60.0)
    reo = float(np.interp(t_flick, r.ts, r.reorientation)) if np.isfinite(t_flick) else np.nan
    if tuple(res) == (20, 12, 100) and save:
        np.savez(save, ts=r.ts, ys=r.ys)
    return dict(
        resolution=list(res),
        rtol=rtol,
        stepper=stepper,
        contact_width_nm=width_nm,
        flick_time_ms=1e3 * t_flick,
        max_hook_deg=float(np.max(r.hook_angle)),
        max_flagellum_deg=float(np.max(r.flagellum_angle)),
        reorientation_deg=reo,
        end_ms=1e3 * float(r.ts[-1]),
        stopped=bool(np.isfinite(r.stop_time)),
        steps=int(r.num_steps),
        wall_s=float(r.wall_time),
        process_wall_s=time.perf_counter() - t0,
    )


def _key(res):
    return "/".join(map(str, res))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, nargs=3, action="append", default=None)
    ap.add_argument("--rtol", type=float, default=1e-3)
    ap.add_argument("--stepper", choices=F.RUN_STEPPERS, default="reuse")
    ap.add_argument("--contact-width", type=float, default=F.CONTACT_WIDTH * 1e9, help="nm")
    ap.add_argument("--save-quick", default="/tmp/flick_quick.npz", help="ts, ys of 20/12/100")
    ap.add_argument("--report", action="store_true", help="only the .md from the .json")
    args = ap.parse_args()
    todo = [] if args.report else [tuple(r) for r in (args.resolution or DEFAULT)]
    load = os.getloadavg()[0]
    path = HERE / "results_flick_resolution.json"
    old = json.loads(path.read_text()) if path.exists() else {"rows": []}
    rows = {
        (_key(r["resolution"]), r["rtol"], r["stepper"], r["contact_width_nm"]): r
        for r in old["rows"]
    }
    for res in todo:
        row = one(res, args.rtol, args.save_quick, args.stepper, args.contact_width)
        rows[(_key(res), args.rtol, args.stepper, args.contact_width)] = row
        print(json.dumps(row), flush=True)
        path.write_text(json.dumps({"rows": list(rows.values())}, indent=1))
    lines = [
        "# Resolution study of the flick",
        "",
        "`python benchmarks/flick_resolution.py [--rtol R] [--resolution NH NF NB ...]`, 2 "
        f"shared CPU cores (load average {load:.1f} at the start of the last invocation). "
        f"`flick.run_flick` at k_H = {K_H}, {np.degrees(TILT):.0f} deg initial hook tilt, "
        f"{1e3 * DURATION:.0f} ms (the `flick` stage's flick), saved every 0.1 ms; flick "
        "time: the flagellum deflection first at 60 deg (interpolated); the largest "
        "deflections over the run; the body's reorientation at the flick. A run ends at its "
        "duration or where the rod leaves the model (`hook_contact`). rtol: the step "
        "control (rtol = atol); stepper: ROS2 (`reuse`, the default) or the third-order "
        "W-method ROS34PW2; penalty onset: the steric penalty's `contact_width` (0: kinked, "
        "max(0, overlap); > 0: rounded, `flick.contact_ramp`).",
        "",
        "| hook/flagellum/body | stepper | rtol | penalty onset (nm) | flick time (ms) | "
        "largest hook deflection (deg) | largest flagellum deflection (deg) | "
        "reorientation at the flick (deg) | run ends (ms) | steps | wall (min) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    order = sorted(rows.items(), key=lambda kv: (kv[0][3], kv[0][2], -kv[0][1], kv[0][0]))
    for (k, rt, st, cw), r in order:
        lines.append(
            f"| {k} | {NAMES[st]} | {rt:g} | {cw:g} | {r['flick_time_ms']:.2f} | "
            f"{r['max_hook_deg']:.1f} | "
            f"{r['max_flagellum_deg']:.1f} | {r['reorientation_deg']:.1f} | "
            f"{r['end_ms']:.1f}{' (left the model)' if r['stopped'] else ''} | {r['steps']} | "
            f"{r['wall_s'] / 60:.1f} |"
        )
    lines += [
        "",
        "Change of each number from a resolution to the next finer of the same family, and "
        "from a step control to a tighter one (fine / coarse - 1):",
        "",
        "| family | coarse -> fine | " + " | ".join(t for _, t in METRICS) + " |",
        "|---|---|" + "---|" * len(METRICS),
    ]
    rtols = sorted({rt for _, rt, _, _ in rows}, reverse=True)
    keys = sorted({k for k, _, _, _ in rows})
    widths = sorted({cw for _, _, _, cw in rows})
    ros2 = "reuse"
    # resolution and step-control families for each stepper and penalty onset; then ROS2 ->
    # ROS34PW2 and kinked -> rounded at the same resolution and rtol
    pairs = [
        (f, (_key(a), rt, st, cw), (_key(b), rt, st, cw))
        for f, a, b in PAIRS
        for rt in rtols
        for st in NAMES
        for cw in widths
    ]
    pairs += [
        ("step control", (k, a, st, cw), (k, b, st, cw))
        for k in keys
        for i, a in enumerate(rtols)
        for b in rtols[i + 1 :]
        for st in NAMES
        for cw in widths
    ]
    pairs += [
        ("stepper", (k, rt, ros2, cw), (k, rt, "ros34pw2", cw))
        for k in keys
        for rt in rtols
        for cw in widths
    ]
    pairs += [
        ("penalty onset", (k, rt, st, 0.0), (k, rt, st, cw))
        for k in keys
        for rt in rtols
        for st in NAMES
        for cw in widths
        if cw > 0
    ]
    for fam, a, b in pairs:
        ra, rb = rows.get(a), rows.get(b)
        if ra is None or rb is None:
            continue
        cells = [f"{100 * (rb[m] / ra[m] - 1):+.1f}%" for m, _ in METRICS]
        if fam == "stepper":
            what = f"{a[0]}, rtol {a[1]:g}: ROS2 -> ROS34PW2"
        elif fam == "penalty onset":
            what = f"{a[0]}, {NAMES[a[2]]}, rtol {a[1]:g}: kinked -> rounded {b[3]:g} nm"
        elif a[0] != b[0]:
            what = f"{a[0]} -> {b[0]} ({NAMES[a[2]]}, rtol {a[1]:g}, onset {a[3]:g} nm)"
        else:
            what = f"{a[0]}: {NAMES[a[2]]}, rtol {a[1]:g} -> {b[1]:g} (onset {a[3]:g} nm)"
        lines.append(f"| {fam} | {what} | " + " | ".join(cells) + " |")
    (HERE / "results_flick_resolution.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
