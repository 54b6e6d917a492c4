"""Benchmark of jaxflick.flick (body + flexible hook + flexible flagellum, full interaction).

    python benchmarks/flick.py [--quick] [--window 0.05]

1. The coupled hydrodynamic matrices (`hydro_matrices`: rod-rod and rod-body kernels with
   segment spreading, the body Schur complement) in JAX (jit) against a plain NumPy
   implementation of the same computation, run in the same process: ratio of run times;
   compile time reported separately; the two results agree to round-off (checked).
2. Time integration: a 50 ms forward run (`--window`) at the default resolution (hook 20,
   flagellum 30, body 200 points) for k_H = 1 (stable run), compile time (first call over a
   tiny window) separately; its wall time against the aim (60 s on 2 cores) and the peak
   memory (ru_maxrss) against 24 GB.
3. Profile of one step (`--profile`): each jitted piece of a ROS2 step of
   `flick.simulate` timed separately on the same state (block_until_ready, median of
   repeats): the hydrodynamic matrices, the elastic (and contact) loads and their Jacobian,
   one right-hand side with the matrices given, its Jacobian (jacfwd, matrices frozen), the
   LU factorization and solves of the W-matrix; with the step and rejection counts and the
   revolutions of a short run, the run's wall time per step against the sum of its pieces
   (the rest is loop and Python overhead between compiled chunks), at `--resolution`
   (quick by default). `--contact FILE.npz` (arrays `ts`, `ys` of a k_H = 0.25 flick run at
   that resolution, e.g. saved from `flick.run_flick(0.25, duration=15e-3, n_save=151,
   resolution="quick", tilt=0.3)`) adds the same profile from its first saved state with
   the steric contact active.
4. Baseline against the fast configuration (`--compare`), in one process at the default
   resolution, k_H = 1 forward run from a 2.9 deg tilt: the baseline (today's stepper,
   `stepper="baseline"`, and the same quadrature on every node, `n_sub="uniform"`) and the
   fast one (`stepper="reuse"`, per-node quadrature, coloured elastic Jacobian): compile
   time (first call over a tiny window) apart, wall per simulated ms, steps, the ratio, and
   the accuracy change (end state, speed and motor rate of one against the other). With it,
   the resistance of the rigid hook + flagellum with per-node against uniform quadrature.
   `--accuracy` adds the baseline at `--baseline-rtol` (default 1e-4), the fast
   configuration with ROS34PW2 at rtol 1e-3 and a ROS34PW2 reference at rtol 1e-7: each
   run's end-state error against the reference and the speed-up at equal accuracy.
   With `--contact FILE.npz` instead: through contact, from the flick run's first saved state
   in contact (as in 3.; `--resolution` that of FILE's run, quick by default), over
   `--window` (0.5 ms): the baseline with the kinked penalty onset it was built with, the
   fast ROS2 and the third-order ROS34PW2 with the rounded onset (`flick.contact_ramp`),
   each with its error at the end against a ROS34PW2 run at rtol 1e-7.
5. The flick (`--flick`): the flick stage's k_H = 0.25 flick (15 ms from a 17 deg tilt, at
   its resolution, stepper and rtol) with its compilation apart, against the 3 min aim; with
   `--baseline`, the baseline configuration of 4. over the same 15 ms first, in the same
   process, at `--baseline-rtol` (default 1e-4, where the ROS2 flick time is converged;
   benchmarks/results_flick_resolution.md).
Writes benchmarks/results_flick.md. The Floquet analysis: benchmarks/flick_floquet.py.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import resource  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import equinox as eqx  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from _flick_profile import PROFILE_HEADER, profile, profile_lines  # noqa: E402

import jaxflick  # noqa: E402, F401
from jaxflick import flick as F  # noqa: E402
from jaxflick.flick import _dynamics as D  # noqa: E402
from jaxflick.flick._model import contact_energy  # noqa: E402
from jaxflick.params import HOOK_LENGTH, Motor  # noqa: E402
from jaxflick.rod import sub_points  # noqa: E402
from jaxflick.stokes import rigid_node_modes  # noqa: E402

HERE = Path(__file__).resolve().parent


def _np_pair_blocks(xa, ea, xb, eb, with_torque_source):
    """NumPy regularized Stokeslet / rotlet / dipole blocks (Cortez 2005; Olson et al. 2013)."""
    d = xa[:, None, :] - xb[None, :, :]
    e2 = 0.5 * (ea[:, None] ** 2 + eb[None, :] ** 2)
    r2 = np.sum(d * d, -1)
    dd = r2 + e2
    s = np.sqrt(dd)
    h1 = (r2 + 2 * e2) / (8 * np.pi * dd * s)
    h2 = 1 / (8 * np.pi * dd * s)
    eye = np.eye(3)
    st = h1[..., None, None] * eye + h2[..., None, None] * d[..., :, None] * d[..., None, :]
    q = (2 * r2 + 5 * e2) / (8 * np.pi * dd**2 * s)
    cx = np.zeros(d.shape + (3,))
    cx[..., 0, 1], cx[..., 0, 2] = -d[..., 2], d[..., 1]
    cx[..., 1, 0], cx[..., 1, 2] = d[..., 2], -d[..., 0]
    cx[..., 2, 0], cx[..., 2, 1] = -d[..., 1], d[..., 0]
    rot = -0.5 * q[..., None, None] * cx
    if not with_torque_source:
        return np.concatenate([st, rot], -2)  # (na, nb, 6, 3)
    d72 = dd**3 * s
    d1 = (10 * e2**2 - 7 * e2 * r2 - 2 * r2**2) / (8 * np.pi * d72)
    d2 = (21 * e2 + 6 * r2) / (8 * np.pi * d72)
    dip = 0.25 * (
        d1[..., None, None] * eye + d2[..., None, None] * d[..., :, None] * d[..., None, :]
    )
    top = np.concatenate([st, rot], -1)
    bot = np.concatenate([rot, dip], -1)
    return np.concatenate([top, bot], -2)  # (na, nb, 6, 6)


def numpy_hydro(model, x):
    """The same G, M_eff, R_b as `hydro_matrices`, in NumPy."""
    mu = float(model.viscosity)
    counts = np.asarray(model.n_sub)
    n = counts.size
    pts, owner = [], []
    for c in np.unique(counts):  # every node's quadrature points, weight 1 / count
        idx = np.flatnonzero(counts == c)
        pts.append(np.asarray(sub_points(x, model.rod.ds, int(c)))[idx].reshape(-1, 3))
        owner.append(np.repeat(idx, c))
    pts, owner = np.concatenate(pts), np.concatenate(owner)
    w = np.zeros((n, owner.size))
    w[owner, np.arange(owner.size)] = 1.0 / counts[owner]
    ep = np.asarray(model.node_eps)[owner]
    p = owner.size
    rr = _np_pair_blocks(pts, ep, pts, ep, True).reshape(p, -1)
    rr = (w @ (w @ rr).reshape(n, p, 36).transpose(1, 0, 2).reshape(p, -1)).reshape(n, n, 6, 6)
    a_rr = rr.transpose(1, 2, 0, 3).reshape(6 * n, 6 * n) / mu
    bp, be = np.asarray(model.body_points), np.asarray(model.body_eps)
    rb = (w @ _np_pair_blocks(pts, ep, bp, be, False).reshape(p, -1)).reshape(n, -1, 6, 3)
    a_rb = rb.transpose(0, 2, 1, 3).reshape(6 * n, 3 * bp.shape[0]) / mu
    k = np.zeros((bp.shape[0], 3, 6))
    k[:, :, :3] = np.eye(3)
    k[:, 0, 4], k[:, 0, 5] = bp[:, 2], -bp[:, 1]
    k[:, 1, 3], k[:, 1, 5] = -bp[:, 2], bp[:, 0]
    k[:, 2, 3], k[:, 2, 4] = bp[:, 1], -bp[:, 0]
    k = k.reshape(-1, 6)
    binv = np.asarray(model.body_inverse)
    c = binv @ a_rb.T
    return a_rb @ (binv @ k), a_rr - a_rb @ c, k.T @ binv @ k


def bench_matrices(model, reps):
    x = model.rod.x_ref
    f = eqx.filter_jit(F.hydro_matrices)
    t = time.perf_counter()
    jax.block_until_ready(f(model, x))
    first = time.perf_counter() - t
    t = time.perf_counter()
    for _ in range(reps):
        out = jax.block_until_ready(f(model, x))
    t_jax = (time.perf_counter() - t) / reps
    t = time.perf_counter()
    for _ in range(reps):
        ref = numpy_hydro(model, x)
    t_np = (time.perf_counter() - t) / reps
    err = max(
        float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))
        for a, b in zip((out.g, out.m_eff, out.r_body), ref)
    )
    return dict(compile=first - t_jax, jax=t_jax, numpy=t_np, err=err)


def bench_run(model, window, n_save):
    ts = np.linspace(0.0, window, n_save)
    t = time.perf_counter()
    F.simulate(model, ts[:2] * 1e-3, chunk=1)  # same compiled program, negligible window
    compile_t = time.perf_counter() - t
    sol = F.simulate(model, ts, chunk=1)
    return dict(compile=compile_t, wall=sol.wall_time, steps=sol.num_steps, window=window)


COMPARE_HEADER = "## Baseline against the fast configuration"


def _rod_resistance(model):
    """6 x 6 resistance of the rigid hook + flagellum alone (no body), about the hook base."""
    x = model.rod.x_ref
    k = rigid_node_modes(x, jnp.zeros(3))
    return np.asarray(k.T @ jnp.linalg.solve(model.coupling.mobility(x, None), k))


def _swimmer(res, k_h, torque, law=False, **kw):
    """The coupled swimmer at resolution `res` (hook, flagellum, body) with k_H = EI / (M L_H)
    (L_H = 100 nm), the motor law of `run_flick` if `law`, further keywords to
    `flick_swimmer`."""
    motor = Motor(torque, knee_hz=1700.0, zero_hz=3400.0) if law else Motor(torque)
    return F.flick_swimmer(
        n_hook=res[0],
        n_flagellum=res[1],
        n_body=res[2],
        motor=motor,
        hook_stiffness=F.ConstantStiffness(k_h * torque * HOOK_LENGTH),
        **kw,
    )


def quadrature_rows(res):
    """Resistance and free-swimming rigid swimmer: per-node against uniform quadrature."""
    kw = dict(n_hook=res[0], n_flagellum=res[1], n_body=res[2], motor=Motor(2000e-21))
    uni, per = F.flick_swimmer(n_sub="uniform", **kw), F.flick_swimmer(n_sub="per_node", **kw)
    ru, rp = _rod_resistance(uni), _rod_resistance(per)
    su, sp = F.rigid_swimmer(uni), F.rigid_swimmer(per)
    names = ["R_Fx Ux", "R_Fy Uy", "R_Fz Uz", "R_Tx Wx", "R_Ty Wy", "R_Tz Wz"]
    rows = [(nm, ru[i, i], rp[i, i]) for i, nm in enumerate(names)]
    rows.append(("R_Fx Wx (thrust coupling)", ru[0, 3], rp[0, 3]))
    rows.append(("free rigid swimmer: speed (um/s)", 1e6 * su.speed, 1e6 * sp.speed))
    hz = 1 / (2 * np.pi)
    rows.append(("free rigid swimmer: motor rate (Hz)", hz * su.psi_dot, hz * sp.psi_dot))
    pts = (sum(uni.n_sub), sum(per.n_sub))
    return rows, pts


def _run_config(model, ts, stepper, jacobian, label, state0=None, rtol=1e-3):
    kw = dict(chunk=ts.size - 1, stepper=stepper, jacobian=jacobian, state0=state0, rtol=rtol,
              atol=rtol, max_steps=400_000)  # fmt: skip
    t = time.perf_counter()
    tiny = np.array([ts[0], ts[0] + 1e-3 * (ts[1] - ts[0])])
    F.simulate(model, tiny, **kw)  # compile (same program, negligible window)
    compile_t = time.perf_counter() - t
    sol = F.simulate(model, ts, **kw)
    ys = sol.ys
    window = ts[-1] - ts[0]
    out = dict(
        label=label,
        compile=compile_t,
        wall=sol.wall_time,
        steps=sol.num_steps,
        rejected=sol.num_rejected,
        speed=float(np.linalg.norm(ys[-1, :3] - ys[0, :3])) / window,  # um/s
        rate=float(ys[-1, 7] - ys[0, 7]) / window / (2 * np.pi),  # Hz
        x_end=np.asarray(F.lab_rod(model, jnp.asarray(ys[-1]))[0]),
        hook=float(F.deflection(model, sol)[0][-1]),
    )
    print(label, {k: v for k, v in out.items() if k != "x_end"}, flush=True)
    return out


def _replace_section(path, header, lines):
    """Write `lines` (starting with `header`) in place of the section of `path` that starts
    with `header` and runs to the next "## " heading (or append it); the rest is kept."""
    old = path.read_text() if path.exists() else ""
    text = "\n".join(lines).rstrip() + "\n"
    if header in old:
        pre, post = old.split(header, 1)
        nxt = post.find("\n## ")
        rest = post[nxt + 1 :] if nxt >= 0 else ""
        new = pre + text + ("\n" + rest if rest else "")
    else:
        new = old.rstrip() + "\n\n" + text
    path.write_text(new)


def _first_contact(model, path):
    """(t, state) of the first saved state of a flick run (.npz of `ts`, `ys`) in which the
    steric contact of `model` is active."""
    d = np.load(path)
    e = [float(contact_energy(model, D._x_of(model, jnp.asarray(y)))) for y in d["ys"]]
    i = int(np.flatnonzero(np.asarray(e) > 0)[0])
    return float(d["ts"][i]), jnp.asarray(d["ys"][i])


def _end_distance(run, base):
    """Largest node distance (nm) between two runs' end states."""
    return 1e9 * float(np.max(np.linalg.norm(run["x_end"] - base["x_end"], axis=1)))


CONFIGS = (
    ("baseline: uniform quadrature, matrices twice per step, dense J", "uniform", "baseline",
     "dense"),
    ("uniform quadrature, matrices reused, coloured J", "uniform", "reuse", "coloured"),
    ("fast (default): per-node quadrature, matrices reused, coloured J", "per_node", "reuse",
     "coloured"),
)  # fmt: skip
CONTACT_HEADER = "## Through contact: the baseline against the fast configuration"
#: (label, quadrature, stepper, Jacobian, penalty onset (m)) through contact: the baseline
#: with the kinked penalty it was built with, the fast steppers with the rounded default
CONTACT_CONFIGS = (
    ("baseline: uniform quadrature, matrices twice per step, dense J, kinked onset",
     "uniform", "baseline", "dense", 0.0),
    ("fast ROS2 (`reuse`): per-node quadrature, matrices reused, coloured J", "per_node",
     "reuse", "coloured", F.CONTACT_WIDTH),
    ("fast ROS34PW2 (the flick stage's stepper), per-node quadrature, coloured J",
     "per_node", "ros34pw2", "coloured", F.CONTACT_WIDTH),
)  # fmt: skip


def main_compare_contact(args):
    """Baseline against the fast configurations through contact (module doc, 4)."""
    res = F.RESOLUTIONS[args.resolution]
    window = args.window or 5e-4
    torque = 2000e-21
    load = os.getloadavg()[0]
    t0, y0 = _first_contact(_swimmer(res, 0.25, torque, law=True), args.contact)
    ts = np.array([t0, t0 + window])

    def config(lab, q, st, jac, width, rtol=1e-3):
        model = _swimmer(res, 0.25, torque, law=True, n_sub=q, contact_width=width)
        return _run_config(model, ts, st, jac, lab, y0, rtol=rtol)

    runs = [config(*c) for c in CONTACT_CONFIGS]
    ref = config("reference: ROS34PW2 at rtol 1e-7", *CONTACT_CONFIGS[-1][1:], rtol=1e-7)
    base = runs[0]
    lines = [
        CONTACT_HEADER
        + " (`python benchmarks/flick.py --compare --contact FILE"
        + (f" --resolution {args.resolution}`)" if args.resolution != "quick" else "`)"),
        "",
        f"Resolution hook {res[0]}, flagellum {res[1]} segments, body {res[2]} points; the "
        f"k_H = 0.25 flick (torque-speed law of `run_flick`) from its first saved state with "
        f"the steric contact active (t = {1e3 * t0:.1f} ms) over {1e3 * window:.2f} ms, one "
        f"compiled call each, rtol = atol = 1e-3; 2 shared CPU cores, load average "
        f"{load:.1f} at the start, all configurations in one process. Error: the largest "
        f"node distance at the end to a ROS34PW2 run at rtol 1e-7 (rounded onset; "
        f"{ref['wall']:.0f} s).",
        "",
        "| configuration | compile (s) | wall (s) | steps (rejected) | speedup | hook angle at "
        "the end (deg) | error at the end (nm) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        lines.append(
            f"| {r['label']} | {r['compile']:.1f} | {r['wall']:.1f} | {r['steps']} "
            f"({r['rejected']}) | {base['wall'] / r['wall']:.2f}x | {r['hook']:.3f} | "
            f"{_end_distance(r, ref):.2f} |"
        )
    lines.append("")
    _replace_section(HERE / "results_flick.md", CONTACT_HEADER, lines)
    print("\n".join(lines))
    print(f"wrote the contact comparison section of {HERE / 'results_flick.md'}")


FLICK_HEADER = "## The k_H = 0.25 flick at the flick stage's setting"


def main_flick(args):
    """The flick stage's k_H = 0.25 flick (`run_flick`, its resolution, stepper, rtol and
    17 deg tilt, 15 ms, no cache) after a 0.2 ms call of the same program that compiles it
    (module doc, 5); with `--baseline` the baseline configuration over the same 15 ms
    first, in the same process."""
    from jaxflick.reproduce import flick as stage

    res = F.RESOLUTIONS[stage.FLICK_RESOLUTION]
    load = os.getloadavg()[0]
    kw = dict(resolution=stage.FLICK_RESOLUTION, tilt=stage.FLICK_TILT, rtol=stage.FLICK_RTOL,
              stepper=stage.FLICK_STEPPER, cache=False)  # fmt: skip
    rows = []
    if args.baseline:
        lab, q, st, jac, width = CONTACT_CONFIGS[0]
        model = _swimmer(res, 0.25, 2000e-21, law=True, n_sub=q, contact_width=width)
        ts = np.linspace(0.0, 15e-3, 151)
        tc = time.perf_counter()
        bkw = dict(tilt=stage.FLICK_TILT, stepper=st, jacobian=jac, chunk=2,
                   rtol=args.baseline_rtol, atol=args.baseline_rtol)  # fmt: skip
        F.simulate(model, ts[:3] * 1e-2, **bkw)
        compile_b = time.perf_counter() - tc
        stop = lambda t, v: F.outside_model(model, v)  # noqa: E731  (as run_flick's)
        sol = F.simulate(model, ts, stop=stop, max_steps=400_000, progress=True, **bkw)
        hook, flag = F.deflection(model, sol)
        t_f, reo = F.flick_event(sol.ts, flag, F.reorientation(model, sol))
        lab = f"{lab}, rtol {args.baseline_rtol:g}"
        rows.append((lab, compile_b, sol.wall_time, sol.num_steps, t_f, hook.max(), flag.max(),
                     reo))  # fmt: skip
        print(rows[-1], flush=True)
    tc = time.perf_counter()
    F.run_flick(0.25, duration=2e-4, n_save=3, **kw)
    compile_f = time.perf_counter() - tc
    r = F.run_flick(0.25, duration=15e-3, n_save=151, progress=True, **kw)
    rows.append((f"default: {stage.FLICK_STEPPER.upper()}, rtol {stage.FLICK_RTOL:g}, rounded "
                 "onset", compile_f, r.wall_time, r.num_steps, r.flick_time,
                 np.nanmax(r.hook_angle), np.nanmax(r.flagellum_angle),
                 r.flick_reorientation))  # fmt: skip
    print(rows[-1], flush=True)
    lines = [
        FLICK_HEADER
        + " (`python benchmarks/flick.py --flick"
        + (" --baseline`)" if args.baseline else "`)"),
        "",
        f"`run_flick(0.25, duration=15e-3, n_save=151)` at the flick stage's setting "
        f"(resolution hook {res[0]}, flagellum {res[1]} segments, body {res[2]} points, "
        f"17 deg initial tilt), no cache; compile: a 0.2 ms call of the same program first; "
        f"2 shared CPU cores, load average {load:.1f} at the start. Flick time: the saved "
        "state (0.1 ms apart) at which the flagellum deflection first reaches 60 deg.",
        "",
        "| configuration | compile (s) | wall (s, compile apart) | steps | flick time (ms) | "
        "largest hook / flagellum deflection (deg) | reorientation at the flick (deg) |",
        "|---|---|---|---|---|---|---|",
    ]
    for lab, comp, wall, steps, t_f, hk, fl, reo in rows:
        lines.append(
            f"| {lab} | {comp:.1f} | {wall:.0f} ({wall / 60:.2f} min) | {steps} | "
            f"{1e3 * t_f:.1f} | {hk:.1f} / {fl:.1f} | {reo:.1f} |"
        )
    lines.append("")
    if len(rows) == 2:
        lines += [f"Speed-up over the baseline (wall, compile apart): "
                  f"{rows[0][2] / rows[1][2]:.1f}x (aim: 8x). Aim for the flick: 3 min.",
                  ""]  # fmt: skip
    else:
        lines += ["Aim: 3 min. The baseline over the whole flick is not in this run "
                  "(`--baseline`).", ""]  # fmt: skip
    _replace_section(HERE / "results_flick.md", FLICK_HEADER, lines)
    print("\n".join(lines))


def main_compare(args):
    """Baseline against the fast configuration (module doc, 4)."""
    res = F.RESOLUTIONS["quick" if args.quick else "default"]
    window = args.window or 1e-3
    k_h, torque = 1.0, 2000e-21
    load = os.getloadavg()[0]
    ts = np.linspace(0.0, window, 2)

    rows, pts = quadrature_rows(res)
    runs = [
        _run_config(_swimmer(res, k_h, torque, n_sub=q), ts, st, jac, lab)
        for lab, q, st, jac in CONFIGS
    ]
    base = runs[0]
    if args.accuracy:  # the baseline at a tighter rtol, ROS34PW2 and a reference (module doc)
        lab, q, st, jac = CONFIGS[0]
        brtol = args.baseline_rtol
        runs.append(
            _run_config(
                _swimmer(res, k_h, torque, n_sub=q),
                ts,
                st,
                jac,
                f"{lab}, rtol {brtol:g}",
                rtol=brtol,
            )  # fmt: skip
        )
        fast = _swimmer(res, k_h, torque)
        runs.append(_run_config(fast, ts, "ros34pw2", "coloured", "fast, ROS34PW2"))
        ref = _run_config(fast, ts, "ros34pw2", "coloured", "reference", rtol=1e-7)
    lines = [
        COMPARE_HEADER
        + " (`python benchmarks/flick.py --compare"
        + (" --accuracy" if args.accuracy else "")
        + (f" --window {args.window:g}`)" if args.window else "`)"),
        "",
        f"Resolution hook {res[0]}, flagellum {res[1]} segments, body {res[2]} points; k_H = "
        f"{k_h}, {torque * 1e21:.0f} pN nm, forward run from a 2.9 deg tilt over "
        f"{1e3 * window:.2f} ms (one compiled call, rtol = atol = 1e-3); 2 shared CPU cores, "
        f"load average {load:.1f} at the start, all configurations in one process.",
        "",
        "| configuration | compile (s) | wall (s) | wall per simulated ms (s) | steps (rejected)"
        " | speedup | 50 ms projected (min) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        per_ms = r["wall"] / (1e3 * window)
        lines.append(
            f"| {r['label']} | {r['compile']:.1f} | {r['wall']:.1f} | {per_ms:.2f} | "
            f"{r['steps']} ({r['rejected']}) | {base['wall'] / r['wall']:.2f}x | "
            f"{50 * per_ms / 60:.1f} |"
        )
    lines += [
        "",
        "| configuration | speed (um/s) | motor rate (Hz) | hook angle at the end (deg) | "
        "max node distance to the baseline's at the end (nm) |",
        "|---|---|---|---|---|",
    ]
    for r in runs:
        dx = _end_distance(r, base)
        lines.append(
            f"| {r['label']} | {r['speed']:.3f} | {r['rate']:.2f} | {r['hook']:.3f} | {dx:.2f} |"
        )
    if args.accuracy:
        lines += [
            "",
            f"Accuracy: the largest node distance at the end to a ROS34PW2 run at rtol 1e-7 "
            f"({ref['wall']:.0f} s, {ref['steps']} steps); rtol = atol = 1e-3 unless given.",
            "",
            "| configuration | wall (s) | error at the end (nm) | speedup over the baseline "
            f"at rtol {brtol:g} |",
            "|---|---|---|---|",
        ]
        tight = runs[-2]
        for r in runs:
            lines.append(
                f"| {r['label']} | {r['wall']:.1f} | {_end_distance(r, ref):.2f} | "
                f"{tight['wall'] / r['wall']:.2f}x |"
            )
        good = [r for r in runs if _end_distance(r, ref) <= _end_distance(tight, ref)]
        best = min(good, key=lambda r: r["wall"])
        lines += [
            "",
            f"At the accuracy of the baseline at rtol {brtol:g} "
            f"({_end_distance(tight, ref):.2f} nm), the cheapest run at least as accurate "
            f"({best['label']}: {_end_distance(best, ref):.2f} nm) takes "
            f"{tight['wall'] / best['wall']:.1f}x less wall time.",
        ]
    lines += [
        "",
        f"Resistance of the rigid hook + flagellum alone (about the hook base, SI units) and "
        f"the free rigid swimmer (`rigid_swimmer`), per-node quadrature ({pts[1]} points) "
        f"against the same count on every node ({pts[0]} points):",
        "",
        "| quantity | uniform | per-node | change |",
        "|---|---|---|---|",
    ]
    for nm, a, b in rows:
        lines.append(f"| {nm} | {float(a):.5g} | {float(b):.5g} | {100 * (b / a - 1):+.3f}% |")
    lines.append("")
    _replace_section(HERE / "results_flick.md", COMPARE_HEADER, lines)
    print("\n".join(lines))
    print(f"wrote the comparison section of {HERE / 'results_flick.md'}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="quick resolution, short window")
    ap.add_argument("--window", type=float, default=None, help="simulated time (s)")
    ap.add_argument("--profile", action="store_true", help="only the profile of one step")
    ap.add_argument("--contact", default=None, help="flick run .npz for the contact profile")
    ap.add_argument("--compare", action="store_true", help="baseline against the fast setup")
    ap.add_argument(
        "--resolution",
        default="quick",
        choices=("quick", "default"),
        help="resolution of --profile and --compare --contact (that of the FILE's run)",
    )
    ap.add_argument("--flick", action="store_true", help="the k_H = 0.25 flick (5.)")
    ap.add_argument("--baseline", action="store_true", help="with --flick: the baseline too")
    ap.add_argument("--accuracy", action="store_true", help="with --compare: at equal accuracy")
    ap.add_argument("--baseline-rtol", type=float, default=1e-4, help="its rtol (= atol)")
    args = ap.parse_args()
    if args.flick:
        return main_flick(args)
    if args.compare:
        return main_compare_contact(args) if args.contact else main_compare(args)
    if args.profile:
        return main_profile(args)
    res = F.RESOLUTIONS["quick" if args.quick else "default"]
    window = args.window or (2e-4 if args.quick else 50e-3)
    k_h, torque = 1.0, 2000e-21
    model = _swimmer(res, k_h, torque)
    load = os.getloadavg()[0]
    mb = bench_matrices(model, 3 if args.quick else 10)
    print("matrices", mb, flush=True)
    rb = bench_run(model, window, 3 if args.quick else 6)
    print("run", rb, flush=True)
    per_ms = rb["wall"] / (1e3 * window)
    rss_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    lines = [
        "# Flick simulation (`jaxflick.flick`) benchmark",
        "",
        f"`python benchmarks/flick.py{' --quick' if args.quick else ''}"
        f"{f' --window {args.window}' if args.window else ''}`, 2 CPU cores, float64,"
        f" single-threaded OpenBLAS, load average {load:.1f} at the start. Resolution: hook "
        f"{res[0]}, flagellum {res[1]} segments, body {res[2]} points; k_H = {k_h}, motor "
        f"torque {torque * 1e21:.0f} pN nm (stable forward run).",
        "",
        "| computation | JAX | NumPy baseline | NumPy / JAX | compile (s) |",
        "|---|---|---|---|---|",
        f"| coupled hydrodynamic matrices (Schur complement), one evaluation | "
        f"{1e3 * mb['jax']:.1f} ms | {1e3 * mb['numpy']:.1f} ms | "
        f"{mb['numpy'] / mb['jax']:.1f}x | {mb['compile']:.1f} |",
        "",
        f"JAX and NumPy matrices agree to {mb['err']:.1e} (max relative).",
        "",
        "| time integration | value |",
        "|---|---|",
        f"| compile (s) | {rb['compile']:.1f} |",
        f"| simulated window | {1e3 * window:.2f} ms, {rb['steps']} steps |",
        f"| wall of the run (compile apart) | {rb['wall']:.1f} s |",
        f"| wall per simulated ms | {per_ms:.2f} s |",
        f"| 50 ms at this rate | {50 * per_ms:.0f} s (aim: 60 s) |",
        f"| peak memory (ru_maxrss) | {rss_gb:.2f} GB (aim: 24 GB) |",
        "",
        "From a 2.9 deg hook tilt the run settles onto its orbit; a flick (large deflection, "
        "contact) takes about three times as many steps per motor turn (the profile below).",
    ]
    name = "results_flick_quick.md" if args.quick else "results_flick.md"
    old = (HERE / name).read_text() if (HERE / name).exists() else ""
    keep = PROFILE_HEADER + old.split(PROFILE_HEADER)[1] if PROFILE_HEADER in old else ""
    (HERE / name).write_text("\n".join(lines) + "\n" + ("\n" + keep if keep else ""))
    print(f"wrote {HERE / name}")


def main_profile(args):
    """Profile at `--resolution` (quick: hook 20, flagellum 12, body 100), k_H = 1 forward run
    from a 2.9 deg tilt after 0.3 ms; with `--contact`, k_H = 0.25 from the flick run's first
    saved state with contact (module doc, 3)."""
    res = F.RESOLUTIONS[args.resolution]
    torque = 2000e-21
    load = os.getloadavg()[0]

    window = args.window or 1e-3
    fwd = _swimmer(res, 1.0, torque)
    warm = F.simulate(fwd, np.array([0.0, 3e-4]), tilt=0.05, chunk=1)
    v = jnp.asarray(warm.ys[-1])
    p_fwd = profile(fwd, v, 3e-4, window, 11)
    print("forward", p_fwd, flush=True)
    lines = [
        PROFILE_HEADER
        + " (`python benchmarks/flick.py --profile"
        + (f" --resolution {args.resolution}`)" if args.resolution != "quick" else "`)"),
        "",
        f"Resolution hook {res[0]}, flagellum {res[1]} segments, body {res[2]} points, "
        f"2 shared CPU cores, load average {load:.1f} at the start (absolute "
        "times vary with the other jobs on the shared cores; the shares are what matters). "
        "Pieces of the default stepper "
        "timed apart on the same state; a step = one trial step (the hydrodynamic matrices and the "
        "right-hand side at its stage point, LU of the W-matrix, 3 solves) + `_derivs` at "
        "the accepted state (f, df/dt by jvp and the coloured J, with the stage point's "
        "matrices reused).",
        "",
    ]
    lines += profile_lines("Forward run, k_H = 1, state at 0.3 ms from a 2.9 deg tilt", p_fwd)
    if args.contact:
        flick = _swimmer(res, 0.25, torque, law=True)
        t_con, y_con = _first_contact(flick, args.contact)
        p_con = profile(flick, y_con, t_con, window, 11)
        print("contact", p_con, flush=True)
        lines += profile_lines(
            f"Through contact, k_H = 0.25 flick from its first state in contact "
            f"(t = {1e3 * t_con:.1f} ms)",
            p_con,
        )
    else:
        lines += [
            "Through contact: not measured in this run (pass `--contact` with a saved flick "
            "run; the k_H = 0.25 flick reaches contact after ~10 ms, 5-15 min of simulation "
            "at this resolution).",
            "",
        ]
    _replace_section(HERE / "results_flick.md", PROFILE_HEADER, lines)
    print(f"wrote the profile section of {HERE / 'results_flick.md'}")


if __name__ == "__main__":
    main()
