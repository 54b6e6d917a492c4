"""Problem 2 of benchmarks/peers.py at equal accuracy: both codes at several resolutions.

    pip install ".[bench]"            # PyElastica (benchmark-only extra)
    python benchmarks/peers_resolution.py [--quick] [--n 24 48 64 96] [--out FILE]

The Table I helix spun at its base at 1000 rev/s from rest with local resistive-force drag
(the set-up, drag and loads of peers.py), 20 revolutions, at N segments in both codes. At a
given N the two codes solve different discretizations (jaxflick: frames on the nodes, the
drag along the node frame's d3; PyElastica: frames on the elements, the drag on the nodes
along the chord of the two neighbouring nodes), so they agree only as N grows. "Equal
accuracy" is therefore measured against the continuum: the reference is jaxflick's mean
thrust and torque Richardson-extrapolated in N from its two finest runs (order 2, the order
the runs show, printed), PyElastica's own extrapolation is printed beside it as an
independent check, and each code's cost is its run at the smallest N within 1% of the
reference in both thrust and torque.

jaxflick: `rod.simulate` (ROS2) at rtol = atol = 1e-3 (its 20-revolution means move by
< 3e-4 from rtol 1e-2 to 1e-5 in peers.py), compile time (first call, tiny window) apart.
PyElastica: PositionVerlet at density 1e7 kg/m^3 (peers.py's Problem 1 scan: the largest
density that stays within 1%), dt = 0.85 x its stability bound 2 / omega_max at that N (the
fraction Problem 1's step search found at N = 24; halved while a run blows up, the dt used
is listed); checked by a run at dt / 2 and one at density 1e6 kg/m^3 (at half its own
bound's step) over the first revolution (the mean over one revolution from rest, where
inertia weighs most). Wall times are single runs on a shared 2-core machine.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import importlib.metadata  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from _peers_elastica import pe_dt_stability_bound, pe_run, pe_spin_setup  # noqa: E402
from _peers_problem import FREQ, NREV  # noqa: E402
from peers import jf_spin  # noqa: E402

RHO = 1e7  # kg/m^3
DT_FRACTION = 0.85


def pe_spin(n, nrev, rho=RHO, dt_scale=1.0):
    """PyElastica's Problem 2 at N = n: mean axial force (N) and torque (N m) on the fluid."""
    dt = dt_scale * DT_FRACTION * pe_dt_stability_bound(n, rho)
    for _ in range(3):  # halve dt while the run blows up (the bound is an estimate)
        r = pe_run(pe_spin_setup(n, rho), dt, nrev / FREQ, spin=True)
        if r["stable"]:
            break
        dt /= 2
    else:
        raise RuntimeError(f"PyElastica unstable at N = {n}, rho = {rho:g}, dt = {dt:.3e} s")
    return dict(
        force=-r["acc_mean"][0],
        torque=-r["acc_mean"][3],
        steps=r["steps"],
        dt=r["dt"],
        run_s=r["wall_s"] - r["first_s"],
        first_s=r["first_s"],
        per_step_s=r["per_step_s"],
    )


def richardson(values, ns, order=2.0):
    """Continuum limit from the two finest resolutions, error ~ N^-order."""
    (n1, v1), (n2, v2) = sorted(zip(ns, values))[-2:]
    r = (n2 / n1) ** order
    return v2 + (v2 - v1) / (r - 1)


def observed_order(values, ns):
    """Order p of the error ~ N^-p from the three finest runs: the root of
    (v1 - v2) / (v2 - v3) = (N1^-p - N2^-p) / (N2^-p - N3^-p) in (0.1, 8) (NaN without
    one)."""
    if len(values) < 3:
        return float("nan")
    (n1, v1), (n2, v2), (n3, v3) = sorted(zip(ns, values))[-3:]
    target = (v1 - v2) / (v2 - v3)

    def g(p):
        return (n1**-p - n2**-p) / (n2**-p - n3**-p) - target

    lo, hi = 0.1, 8.0
    if not np.isfinite(target) or g(lo) * g(hi) > 0:
        return float("nan")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(lo) * g(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--quick", action="store_true", help="N = 12, 24, 48; 2 revolutions")
    p.add_argument("--n", type=int, nargs="+", default=None, help="segments (default 24 48 64 96)")
    p.add_argument("--out", default=None, help="markdown results file")
    a = p.parse_args()
    ns = sorted(a.n or ([12, 24, 48] if a.quick else [24, 48, 64, 96]))
    if len(ns) < 2:
        raise SystemExit("--n needs at least two resolutions (the reference is extrapolated)")
    nrev = 2 if a.quick else NREV
    out = a.out or os.path.join(
        os.path.dirname(__file__),
        "results_peers_resolution_quick.md" if a.quick else "results_peers_resolution.md",
    )
    import jax

    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    jf, pe, checks = {}, {}, {}
    for n in ns:
        jf[n] = jf_spin(n, rtol=1e-3, compile_first=True, nrev=nrev)
        print(f"jaxflick N = {n}: {jf[n]['force']:.6e} N, {jf[n]['torque']:.6e} N m", flush=True)
    for n in ns:
        pe[n] = pe_spin(n, nrev)
        print(f"PyElastica N = {n}: {pe[n]['force']:.6e} N, {pe[n]['torque']:.6e} N m", flush=True)
    for n in ns:  # one revolution: dt / 2 and density / 10 against the same settings
        one = pe_spin(n, 1)
        half = pe_spin(n, 1, dt_scale=0.5)
        light = pe_spin(n, 1, rho=RHO / 10, dt_scale=0.5)
        checks[n] = (one, half, light)
        print(f"PyElastica checks N = {n} done", flush=True)

    def limit(runs, key):
        return richardson([runs[n][key] for n in ns], ns)

    ref_f, ref_t = limit(jf, "force"), limit(jf, "torque")
    lines = [
        "# Problem 2 at equal accuracy: both codes against N (`benchmarks/peers_resolution.py"
        f"{' --quick' if a.quick else ''}`)",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPUs (shared; load average "
        f"{os.getloadavg()[0]:.1f} at the end), jax {jax.__version__}, PyElastica "
        f"{importlib.metadata.version('pyelastica')}, {stamp}. Table I helix spun at "
        f"{FREQ:g} rev/s from rest, {nrev} revolutions, local drag (peers.py). jaxflick ROS2 "
        f"at rtol 1e-3; PyElastica PositionVerlet at density {RHO:.0e} kg/m^3, dt = "
        f"{DT_FRACTION} x its stability bound. Mean axial force F_x and torque T_x the "
        "filament exerts on the fluid.",
        "",
        f"Continuum reference (jaxflick, extrapolated from N = {ns[-2]}, {ns[-1]} with order 2; "
        f"observed order {observed_order([jf[n]['force'] for n in ns], ns):.2f} in F_x, "
        f"{observed_order([jf[n]['torque'] for n in ns], ns):.2f} in T_x): "
        f"F_x = {ref_f * 1e12:.5f} pN, T_x = {ref_t * 1e18:.5f} pN um. PyElastica's own "
        f"extrapolation (observed order "
        f"{observed_order([pe[n]['force'] for n in ns], ns):.2f}, "
        f"{observed_order([pe[n]['torque'] for n in ns], ns):.2f}): "
        f"F_x = {limit(pe, 'force') * 1e12:.5f} pN "
        f"({limit(pe, 'force') / ref_f - 1:+.2%}), T_x = {limit(pe, 'torque') * 1e18:.5f} "
        f"pN um ({limit(pe, 'torque') / ref_t - 1:+.2%}).",
        "",
        "| N | code | steps (PyElastica: dt) | compile or first 20 steps (s) | run (s) | "
        "F_x (pN) | T_x (pN um) | vs reference: F_x, T_x | PyElastica vs jaxflick at this N: "
        "F_x, T_x |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    best = {}
    for n in ns:
        for code, r in (("jaxflick", jf[n]), ("PyElastica", pe[n])):
            ef, et = r["force"] / ref_f - 1, r["torque"] / ref_t - 1
            if max(abs(ef), abs(et)) <= 0.01 and code not in best:
                best[code] = (n, r)
            comp = r["compile_s"] if code == "jaxflick" else r["first_s"]
            cross = (
                f"{pe[n]['force'] / jf[n]['force'] - 1:+.2%}, "
                f"{pe[n]['torque'] / jf[n]['torque'] - 1:+.2%}"
                if code == "PyElastica"
                else "-"
            )
            steps = str(r["steps"]) if code == "jaxflick" else f"{r['steps']} ({r['dt']:.2e} s)"
            lines.append(
                f"| {n} | {code} | {steps} | {comp:.1f} | {r['run_s']:.2f} | "
                f"{r['force'] * 1e12:.5f} | {r['torque'] * 1e18:.5f} | {ef:+.2%}, {et:+.2%} "
                f"| {cross} |"
            )
    lines += [
        "",
        "PyElastica's step and density over the first revolution (mean over one revolution "
        "from rest; relative change against the run at the table's settings):",
        "",
        "| N | dt (s) | F_x, T_x (pN, pN um) | dt / 2: change | density / 10: change |",
        "| --- | --- | --- | --- | --- |",
    ]
    for n in ns:
        one, half, light = checks[n]
        lines.append(
            f"| {n} | {one['dt']:.3e} | {one['force'] * 1e12:.5f}, {one['torque'] * 1e18:.5f} | "
            f"{half['force'] / one['force'] - 1:+.1e}, {half['torque'] / one['torque'] - 1:+.1e} "
            f"| {light['force'] / one['force'] - 1:+.1e}, "
            f"{light['torque'] / one['torque'] - 1:+.1e} |"
        )
    lines.append("")
    if len(best) == 2:
        (nj, rj), (npe, rp) = best["jaxflick"], best["PyElastica"]
        lines.append(
            f"**Equal accuracy (within 1% of the continuum reference in F_x and T_x):** "
            f"jaxflick at N = {nj}: {rj['steps']} steps, {rj['run_s']:.2f} s run (compile "
            f"{rj['compile_s']:.0f} s, once per shape); PyElastica at N = {npe}: {rp['steps']} "
            f"steps, {rp['run_s']:.2f} s run. Ratio PyElastica / jaxflick run: "
            f"**{rp['run_s'] / rj['run_s']:.2f}x** "
            f"({rp['run_s'] / (rj['run_s'] + rj['compile_s']):.2f}x with jaxflick's compile)."
        )
    else:
        missing = [c for c in ("jaxflick", "PyElastica") if c not in best]
        lines.append(
            f"**Equal accuracy not reached** by {', '.join(missing)} at N <= {ns[-1]} (1% of "
            "the continuum reference in F_x and T_x)."
        )
    with open(out, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {out}")


if __name__ == "__main__":
    sys.exit(main())
