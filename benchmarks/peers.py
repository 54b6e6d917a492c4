"""Side by side with PyElastica: the same micro-scale filament problems, equal accuracy, measured.

    pip install ".[bench]"            # PyElastica (benchmark-only extra)
    python benchmarks/peers.py [--quick] [--n 24] [--pe-budget 200] [--out FILE]

Both codes: the Table I flagellum (length, filament radius a, EI, GJ, EA, GA), water
(mu = 1e-3 Pa s), local resistive-force drag with the SAME coefficients: zeta_par, zeta_perp
from `jaxflick.rft.drag_coefficients` (Gray-Hancock, length scale the helix pitch), rotation
about the tangent and about the perpendicular axes 4 pi mu a^2 per length
(`jaxflick.rod.LocalDragCoupling` with its defaults). PyElastica gets the drag
as a user forcing (`NoForces` subclass, numba kernel), force on its nodes (tangent: the chord
of the two neighbouring nodes), torque on its elements (material frame); its stiffness
matrices are overwritten with Table I's (diag(GA, GA, EA), diag(EI, EI, GJ)).

Problem 1 (relaxation): the straight rod bent into a circular arc of total angle 90 deg
(nodes on the circle with chords L / N, frames along the arc), released, free ends, until the
tip deflection delta (tip - midpoint, along the midpoint normal; the motion is symmetric, so
the midpoint tangent keeps its direction) decays to 1% of delta_0. Accuracy: the largest
deviation of the tip (both in-plane components, relative to the midpoint) from the reference
over 51 evenly spaced times, in units of delta_0. Reference: jaxflick at rtol = 1e-6 with the
same N (PyElastica's own converged answer differs from it by its discretization, O(ds^2)).

Problem 2 (driven rotation): the Table I helix, base (s = 0) held at the origin and spun
about the helix axis at 1000 rev/s from rest (impulsive start), 20 revolutions; the
time-averaged axial force and torque the filament exerts on the fluid (the motor's thrust and
load), compared. jaxflick: loads from `rod.velocities` at 16 saves per revolution, trapezoid
mean. PyElastica: the drag summed every step (its forcing is called once per PositionVerlet
step), mean over the run; its base is the first node (position) and first element (frame).
At one N the two codes discretize differently (the drag's tangent: node frame vs chord), so
Problem 2 at equal accuracy, against the continuum limit, is benchmarks/peers_resolution.py.

PyElastica at low Reynolds number: it integrates Newton's equations (position Verlet), so
inertia has to be made negligible. Its density rho is the knob: the physical density gives an
inertial time rho A / zeta ~ 1e-10 s, far below every physical time here, but the explicit
step is bounded by the fastest elastic oscillation, the frame rotation against shear and
bending, omega_max^2 ~ (4 EI / ds^2 + GA) / (rho I), so dt_max ~ 2 / omega_max grows like
sqrt(rho). So the density is scanned from high ("mass scaling") to the physical value and
below: for each, the largest dt whose full run stays within 1% of delta_0 of the reference
at every save is found by bisection in log dt (each run stopped as soon as it leaves the
band or blows up); a density whose runs cannot fit the per-run cap is EXTRAPOLATED (steps
at its stability bound x the measured time per step). The setting used for the comparison
is the largest density that meets the 1% target, i.e. the most favourable one for
PyElastica. No extra damping: the drag is the damping (PyElastica's `AnalyticalLinearDamper`
is isotropic and would change the physics). Rotation drag: 4 pi mu a^2 per length about
the tangent and about the perpendicular axes in both codes (`LocalDragCoupling` defaults).

Wall times: jaxflick's compile time is the first call (same shapes, tiny window); the timed run
is the second call. PyElastica's numba kernels are compiled on first use (cached on disk
afterwards): its "first steps" time is reported apart. PyElastica runs are capped at
`--pe-budget` seconds each; a capped run's total time is EXTRAPOLATED from its measured steps
and labelled so. The machine is a shared 2-core VM: ratios from the same process are the
result; absolute times are noisy.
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

try:
    import elastica  # noqa: E402, F401  (checked here for a clear message)
    import numba  # noqa: E402
except ImportError as _e:  # pragma: no cover
    raise SystemExit(
        "benchmarks/peers.py needs PyElastica, a benchmark-only dependency: "
        "pip install '.[bench]' (or pip install pyelastica). Import failed: " + str(_e)
    ) from None

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from _peers_elastica import (  # noqa: E402
    pe_dt_stability_bound,
    pe_relax_setup,
    pe_run,
    pe_search_dt,
    pe_spin_setup,
)
from _peers_problem import (  # noqa: E402
    EA,
    EI,
    EZ,
    FL,
    FREQ,
    GA,
    GJ,
    MU,
    NREV,
    OMEGA,
    ZPAR,
    ZPERP,
    ZROT,
    A,
    L,
    _timed,
    arc_nodes,
    tip_coords,
    traj_error,
)

import jaxflick  # noqa: F401, E402
from jaxflick import geometry  # noqa: E402
from jaxflick import rod as R  # noqa: E402

# ------------------------------------------------------------------------------------------
# jaxflick
# ------------------------------------------------------------------------------------------


def jf_coupling(rod, kind):
    if kind == "local":
        return R.LocalDragCoupling.for_rod(rod, MU, ZPAR, ZPERP, zeta_rot=ZROT)
    return R.CentrelineCoupling(viscosity=MU, eps=3 * A)


def jf_relax_setup(n):
    rod = R.straight_rod(L, n, EI=EI, GJ=GJ, EA=EA, GA=GA, radius=A)
    x, phi = arc_nodes(n)
    qz = jax.vmap(lambda p: geometry.qaxisangle(jnp.asarray(EZ), p))(jnp.asarray(phi))
    q = geometry.qmul(qz, rod.q_ref)
    return rod, R.RodState(jnp.asarray(x), q)


def jf_relax(n, ts, kind="local", rtol=1e-3, atol=None, compile_first=True):
    """Problem 1 in jaxflick. Returns dict xs, steps, rejected, compile_s, run_s."""
    rod, st0 = jf_relax_setup(n)
    cp = jf_coupling(rod, kind)
    atol = rtol if atol is None else atol
    ts = jnp.asarray(ts)

    def run(tt):
        return R.simulate(
            rod,
            cp,
            None,
            tt,
            state0=st0,
            rtol=rtol,
            atol=atol,
            dt0=1e-9,
            dt_max=1e-3,
            max_steps=400_000,
        )

    comp = 0.0
    if compile_first:
        _, comp = _timed(lambda: run(ts * 1e-6).x)
    sol, wall = _timed(lambda: run(ts))
    return dict(
        xs=np.asarray(sol.x),
        steps=int(sol.num_steps),
        rejected=int(sol.num_rejected),
        compile_s=comp,
        run_s=wall,
    )


def jf_spin(n, kind="local", rtol=1e-3, atol=None, compile_first=True, nrev=NREV):
    """Problem 2 in jaxflick: mean axial force and torque on the fluid (N, N m)."""
    rod = R.helix_rod(FL, n)
    cp = jf_coupling(rod, kind)
    base = R.SteadyRotation(omega=OMEGA)
    atol = rtol if atol is None else atol
    ts = jnp.linspace(0.0, nrev / FREQ, 16 * nrev + 1)

    def run(tt):
        return R.simulate(
            rod, cp, base, tt, rtol=rtol, atol=atol, dt0=1e-7, dt_max=1e-4, max_steps=400_000
        )

    @jax.jit
    def loads(ts, xs, qs):
        def one(t, x, q):
            _, _, g, m = R.velocities(rod, cp, base, t, x, q)
            return jnp.concatenate(R.total_load(x, g, m, jnp.zeros(3)))

        return jax.vmap(one)(ts, xs, qs)

    comp = 0.0
    if compile_first:
        _, comp = _timed(lambda: run(ts * 1e-6).x)
    sol, wall = _timed(lambda: run(ts))
    ft = np.asarray(loads(sol.ts, sol.x, sol.q))
    tt = np.asarray(ts)
    mean = np.trapezoid(ft, tt, axis=0) / (tt[-1] - tt[0])
    half = tt >= tt[-1] / 2
    mean2 = np.trapezoid(ft[half], tt[half], axis=0) / (tt[-1] - tt[half][0])
    return dict(
        ts=tt,
        ft=ft,
        force=mean[0],
        torque=mean[3],
        force_2nd=mean2[0],
        torque_2nd=mean2[3],
        steps=int(sol.num_steps),
        rejected=int(sol.num_rejected),
        compile_s=comp,
        run_s=wall,
    )


# ------------------------------------------------------------------------------------------
# The study
# ------------------------------------------------------------------------------------------


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--quick", action="store_true", help="N = 16, one density, 2 revolutions")
    p.add_argument("--n", type=int, default=None, help="segments (even; default 24, quick 16)")
    p.add_argument("--pe-budget", type=float, default=200.0, help="cap per PyElastica run (s)")
    p.add_argument("--densities", type=float, nargs="*", default=None, help="kg/m^3 to scan")
    p.add_argument("--skip-stokeslet", action="store_true", help="no coupling (b) runs")
    p.add_argument("--out", default=None, help="markdown results file")
    a = p.parse_args()
    n = a.n or (16 if a.quick else 24)
    if n % 2:
        raise SystemExit(f"--n = {n} must be even (a node at the midpoint)")
    dens = a.densities or ([1e7] if a.quick else [1e8, 1e7, 1e6, 1e5, 1e3])
    nrev = 2 if a.quick else NREV
    out = a.out or os.path.join(
        os.path.dirname(__file__), "results_peers_quick.md" if a.quick else "results_peers.md"
    )
    open(out, "w").close()

    def say(s=""):  # written as it goes: a run stopped midway keeps its measured rows
        print(s, flush=True)
        with open(out, "a") as f:
            f.write(s + "\n")

    # ---- Problem 1 reference and end time
    x0, _ = arc_nodes(n)
    delta0 = float(tip_coords(x0[None])[0, 1])
    t_guess = 3e-3
    ts_g = np.linspace(0, t_guess, 201)
    ref_g = jf_relax(n, ts_g, rtol=1e-5, compile_first=True)
    dl = tip_coords(ref_g["xs"])[:, 1] / delta0
    j = int(np.argmax(dl <= 0.01))
    if dl[j] > 0.01:
        raise SystemExit(f"tip deflection {dl[-1]:.3g} delta_0 at {t_guess} s: raise t_guess")
    t1 = float(ts_g[j - 1] + (ts_g[j] - ts_g[j - 1]) * (dl[j - 1] - 0.01) / (dl[j - 1] - dl[j]))
    ts = np.linspace(0, t1, 51)
    ref = jf_relax(n, ts, rtol=1e-6, compile_first=False)
    ref_tip = tip_coords(ref["xs"])
    ref7 = jf_relax(n, ts, rtol=1e-5, compile_first=False)
    say(f"# Side by side with PyElastica (`benchmarks/peers.py{' --quick' if a.quick else ''}`)")
    say()
    say(
        f"Machine: {platform.machine()}, {os.cpu_count()} CPUs (shared; load average "
        f"{os.getloadavg()[0]:.1f} at the start), jax {jax.__version__}, PyElastica "
        f"{importlib.metadata.version('pyelastica')}, numba "
        f"{numba.__version__}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. "
        f"N = {n} segments in both codes. Drag: zeta_par = {ZPAR:.4e}, zeta_perp = "
        f"{ZPERP:.4e} N s/m^2 (Gray-Hancock), zeta_rot = {ZROT:.3e} N s."
    )
    say()
    say("## Problem 1: relaxation of a 90 deg arc (free ends, local drag)")
    say()
    say(
        f"delta_0 = {delta0 * 1e6:.4f} um; the tip deflection reaches 1% of it at "
        f"t_1 = {t1 * 1e3:.4f} ms (jaxflick reference, rtol 1e-6: {ref['steps']} steps). "
        f"Reference check: rtol 1e-5 vs 1e-6 differ by "
        f"{traj_error(ref7['xs'], ref_tip, delta0):.1e} delta_0. jaxflick compile time (first "
        f"call; later calls with the same shapes reuse it): {ref_g['compile_s']:.1f} s."
    )
    say()
    rows = []
    chosen_jf = None
    for rt in (1e-2, 3e-3, 1e-3, 3e-4):
        r = jf_relax(n, ts, rtol=rt)
        err = traj_error(r["xs"], ref_tip, delta0)
        rows.append((rt, r, err))
        if chosen_jf is None and err <= 0.01:
            chosen_jf = (rt, r, err)
    say("jaxflick (ROS2, local drag), tolerance scan (atol = rtol):")
    say()
    say("| rtol | steps (rejected) | tiny-window call (s) | run (s) | max tip error / delta_0 |")
    say("| --- | --- | --- | --- | --- |")
    for rt, r, err in rows:
        say(
            f"| {rt:g} | {r['steps']} ({r['rejected']}) | {r['compile_s']:.2f} | "
            f"{r['run_s']:.3f} | {err:.2e} |"
        )
    say()

    # ---- PyElastica density scan
    say(
        "PyElastica (PositionVerlet), density scan. For each density: the largest dt whose "
        "full run stays within 1% of delta_0 of the reference at every save (bisection in "
        "log dt on full runs, each stopped as soon as it leaves the 1% band or blows up); "
        "densities whose runs cannot fit the per-run cap are EXTRAPOLATED from the "
        "stability bound 2 / omega_max and the measured time per step."
    )
    say()
    say(
        "| density (kg/m^3) | inertial time rho A / zeta_perp (s) | 2 / omega_max (s) | "
        "largest accurate dt (s) | steps | wall (s) | max tip error / delta_0 | "
        "vs its own dt/2 run | dt tried (outcome) |"
    )
    say("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    pe_rows = []
    area = np.pi * A**2
    per_step_seen = []
    for rho in dens:
        bound = pe_dt_stability_bound(n, rho)
        est_steps = int(t1 / bound)
        if per_step_seen and est_steps * np.median(per_step_seen) > a.pe_budget:
            ps = float(np.median(per_step_seen))
            say(
                f"| {rho:.0e} | {rho * area / ZPERP:.1e} | {bound:.2e} | - | >= {est_steps} | "
                f">= {est_steps * ps:.0f} (EXTRAPOLATED: {ps * 1e6:.0f} us/step, at the "
                f"stability bound) | - | - | not run |"
            )
            continue
        best, tried = pe_search_dt(n, rho, t1, len(ts), ref_tip, a.pe_budget)
        tr = "; ".join(f"{d:.2e} ({o})" for d, o in tried)
        if best is None:
            say(
                f"| {rho:.0e} | {rho * area / ZPERP:.1e} | {bound:.2e} | none | - | - | - | - | "
                f"{tr} |"
            )
            continue
        per_step_seen.append(best["per_step_s"])
        err = traj_error(best["xs"], ref_tip, delta0)
        self_err = np.nan
        if 2 * best["wall_s"] < a.pe_budget:
            r2 = pe_run(
                pe_relax_setup(n, rho),
                best["dt"] / 2,
                t1,
                save_every_t=t1 / (len(ts) - 1),
                budget=a.pe_budget,
            )
            if r2["stable"] and not r2["capped"]:
                d2 = tip_coords(best["xs"]) - tip_coords(r2["xs"])
                self_err = float(np.max(np.linalg.norm(d2, axis=1))) / delta0
        pe_rows.append((rho, best["dt"], best, err))
        say(
            f"| {rho:.0e} | {rho * area / ZPERP:.1e} | {bound:.2e} | {best['dt']:.3e} | "
            f"{best['planned']} | {best['wall_s']:.2f} | {err:.2e} | {self_err:.1e} | {tr} |"
        )
    say()
    good = [pr for pr in pe_rows if np.isfinite(pr[3]) and pr[3] <= 0.01]
    if chosen_jf and good:
        rho, dts, r, err = max(good, key=lambda pr: pr[0])
        rt, rj, ej = chosen_jf
        say(
            f"**Equal accuracy (<= 1% of delta_0):** jaxflick rtol {rt:g}: {rj['steps']} steps, "
            f"{rj['run_s']:.3f} s run (error {ej:.1e}); "
            f"PyElastica rho = {rho:.0e}, dt = {r['dt']:.2e} s: {r['planned']} steps, "
            f"{r['wall_s']:.2f} s (error {err:.1e}). Ratio PyElastica / jaxflick run: "
            f"**{r['wall_s'] / rj['run_s']:.1f}x** "
            f"({r['wall_s'] / (rj['run_s'] + ref_g['compile_s']):.2f}x including jaxflick's "
            f"{ref_g['compile_s']:.0f} s compilation); per step: jaxflick "
            f"{rj['run_s'] / rj['steps'] * 1e3:.2f} ms, "
            f"PyElastica {r['per_step_s'] * 1e6:.1f} us."
        )
    else:
        say("**Equal accuracy not reached** by one of the codes (see the tables).")
    say()
    best_pe = max(good, key=lambda pr: pr[0]) if good else None

    # ---- Problem 2
    say(f"## Problem 2: Table I helix spun at its base, {FREQ:g} rev/s, {nrev} revolutions")
    say()
    say(
        "Time-averaged axial force F_x (N) and torque T_x (N m) the filament exerts on the "
        "fluid (over all revolutions from rest; in brackets the second half only)."
    )
    say()
    say(
        "| code | setting | steps | compile, tiny-window call / first 20 steps (s) | run (s) | "
        "F_x (pN) | "
        "T_x (pN um) | vs jaxflick reference |"
    )
    say("| --- | --- | --- | --- | --- | --- | --- | --- |")
    sref = jf_spin(n, rtol=1e-5, compile_first=True, nrev=nrev)
    say(
        f"| jaxflick (reference) | rtol 1e-5 | {sref['steps']} | {sref['compile_s']:.1f} | "
        f"{sref['run_s']:.2f} | "
        f"{sref['force'] * 1e12:.5f} ({sref['force_2nd'] * 1e12:.5f}) | "
        f"{sref['torque'] * 1e18:.5f} ({sref['torque_2nd'] * 1e18:.5f}) | - |"
    )
    spin_jf = None
    for rt in (1e-2, 3e-3, 1e-3):
        s = jf_spin(n, rtol=rt, nrev=nrev)
        df = abs(s["force"] / sref["force"] - 1)
        dtq = abs(s["torque"] / sref["torque"] - 1)
        say(
            f"| jaxflick | rtol {rt:g} | {s['steps']} | {s['compile_s']:.2f} | {s['run_s']:.2f} | "
            f"{s['force'] * 1e12:.5f} | {s['torque'] * 1e18:.5f} | {df:.1e}, {dtq:.1e} |"
        )
        if spin_jf is None and max(df, dtq) <= 0.01:
            spin_jf = (rt, s)
    rho2 = best_pe[0] if best_pe else dens[-1]
    dt2 = best_pe[1] if best_pe else 0.5 * pe_dt_stability_bound(n, rho2)
    r = pe_run(pe_spin_setup(n, rho2), dt2, nrev / FREQ, spin=True, budget=a.pe_budget)
    if not r["stable"]:
        dt2 = dt2 / 2
        r = pe_run(pe_spin_setup(n, rho2), dt2, nrev / FREQ, spin=True, budget=a.pe_budget)
    fx, tx = -r["acc_mean"][0], -r["acc_mean"][3]
    if r["stable"] and not r["capped"]:
        cmp_ = f"{abs(fx / sref['force'] - 1):.1e}, {abs(tx / sref['torque'] - 1):.1e}"
        wall = f"{r['wall_s']:.1f}"
        fxs, txs = f"{fx * 1e12:.5f}", f"{tx * 1e18:.5f}"
    elif r["capped"]:
        wall = f"{r['per_step_s'] * r['planned']:.0f} (EXTRAPOLATED from {r['steps']} steps)"
        # compare over the window it reached, against jaxflick's mean over the same window
        w = sref["ts"] <= r["t"] + 1e-15
        tw = sref["ts"][w]
        mw = np.trapezoid(sref["ft"][w], tw, axis=0) / (tw[-1] - tw[0])
        cmp_ = (
            f"over the first {tw[-1] * FREQ:.2f} rev: {abs(fx / mw[0] - 1):.1e}, "
            f"{abs(tx / mw[3] - 1):.1e} (jaxflick there: {mw[0] * 1e12:.5f} pN, "
            f"{mw[3] * 1e18:.5f} pN um)"
        )
        fxs, txs = f"{fx * 1e12:.5f} (partial)", f"{tx * 1e18:.5f} (partial)"
    else:
        wall, cmp_, fxs, txs = "unstable", "-", "-", "-"
    say(
        f"| PyElastica | rho {rho2:.0e}, dt {r['dt']:.2e} s (Problem 1's largest accurate dt"
        f"{'' if r['dt'] == (best_pe[1] if best_pe else -1) else ', halved: unstable'}) | "
        f"{r['planned']} | {r['first_s']:.2f} | {wall} | {fxs} | {txs} | {cmp_} |"
    )
    say()
    if spin_jf is not None:
        rt, s = spin_jf
        pe_wall = r["wall_s"] if not r["capped"] else r["per_step_s"] * r["planned"]
        lab = "measured" if not r["capped"] else "EXTRAPOLATED"
        say(
            f"**Equal accuracy (<= 1%):** jaxflick rtol {rt:g}: {s['steps']} steps, "
            f"{s['run_s']:.2f} s run (compile {sref['compile_s']:.0f} s, once); PyElastica: "
            f"{r['planned']} steps, {pe_wall:.1f} s ({lab}). Ratio: "
            f"**{pe_wall / s['run_s']:.0f}x** ({lab})."
        )
        say()

    # ---- Regularized Stokeslets (jaxflick only)
    if not a.skip_stokeslet:
        say("## jaxflick with regularized Stokeslets (coupling b, eps = 3a) on the same problems")
        say()
        say("| problem | rtol | steps | compile (s) | run (s) | result |")
        say("| --- | --- | --- | --- | --- | --- |")
        rt = chosen_jf[0] if chosen_jf else 1e-3
        rb = jf_relax(n, ts, kind="stokeslet", rtol=rt)
        dlb = tip_coords(rb["xs"])[-1, 1] / delta0
        say(
            f"| 1: arc relaxation to t_1 | {rt:g} | {rb['steps']} | {rb['compile_s']:.2f} | "
            f"{rb['run_s']:.3f} | delta(t_1) = {dlb:.3f} delta_0 (local drag: 0.010) |"
        )
        rt2 = spin_jf[0] if spin_jf else 1e-3
        sb = jf_spin(n, kind="stokeslet", rtol=rt2, nrev=nrev)
        say(
            f"| 2: spun helix | {rt2:g} | {sb['steps']} | {sb['compile_s']:.2f} | "
            f"{sb['run_s']:.2f} | F_x = {sb['force'] * 1e12:.4f} pN, T_x = "
            f"{sb['torque'] * 1e18:.4f} pN um |"
        )
        say()
    print(f"wrote {out}")


if __name__ == "__main__":
    sys.exit(main())
