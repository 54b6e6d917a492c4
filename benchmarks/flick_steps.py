"""What sets the step of the coupled stepper (jaxflick.flick.simulate, ROS2).

    python benchmarks/flick_steps.py [--resolution NH NF NB] [--window 4e-3] [--long 20e-3]
    python benchmarks/flick_steps.py --methods [--resolution NH NF NB]

The forward run at k_H = 1 from a 2.9 deg hook tilt (the run of benchmarks/flick.py), at the
quick resolution by default:

1. Steps and rejections over `--window` at rtol 1e-3 and 1e-4 with the rod's stretch and
   shear stiffnesses EA, GA as in Table I, 10x softer and 10x stiffer: if the stiff
   stretch/shear modes bounded the step, the step count would follow them (the question an
   inextensible rod formulation answers).
2. The step cap: `dt_max` 1e-4 s (the default) against none, over `--long`, with the speed,
   motor rate and end state against a reference at rtol 1e-5.
3. The error estimate of one trial step split by state component (body pose, motor angle,
   hook and flagellum node positions, hook and flagellum frames), at the state reached after
   half the window, for the mean accepted step there.
4. `--methods`: the second-order ROS2 (`stepper="reuse"`, the default) against the
   third-order W-method ROS34PW2 (`stepper="ros34pw2"`) at rtol 1e-3, 1e-4, 1e-5, each
   against a ROS34PW2 reference at rtol 1e-7: steps, wall time (compilation apart) and the
   end state's error, for the forward run over `--window` and through contact (the k_H =
   0.25 flick of the `flick` stage from a 17 deg tilt with the default motor law, over 0.5
   ms from its first state with the steric contact active, found by a ROS2 run at rtol
   1e-3 saved every 0.1 ms).

5. `--rejections`: what makes the steppers reject through contact (the window of 4.): the
   elementary step controller against the PI one, and the steric penalty's onset kinked
   (`contact_width` = 0) against rounded (the default `flick.CONTACT_WIDTH`), each
   against a ROS34PW2 reference at rtol 1e-7 of its own penalty; the forward run's steps
   under either controller (the defaults: PI for ROS34PW2, elementary for ROS2).

Writes benchmarks/results_flick_steps.md (`--methods`, `--rejections`: their own sections).
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import equinox as eqx  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import jax.scipy.linalg as jsl  # noqa: E402
import numpy as np  # noqa: E402
from flick import _replace_section  # noqa: E402

import jaxflick  # noqa: E402, F401
from jaxflick import flick as F  # noqa: E402
from jaxflick.flick import _dynamics as D  # noqa: E402
from jaxflick.flick._model import contact_energy  # noqa: E402
from jaxflick.flick._simulate import _atol  # noqa: E402
from jaxflick.params import HOOK_LENGTH, Motor  # noqa: E402
from jaxflick.rod._stepper import GAMMA  # noqa: E402

HERE = Path(__file__).resolve().parent
K_H, TORQUE, TILT = 1.0, 2000e-21, 0.05
METHODS_HEADER = "## ROS2 against ROS34PW2"
REJECTIONS_HEADER = "## What makes the steppers reject"


def swimmer(res, stretch=1.0, k_h=K_H, motor=None):
    """The forward-run swimmer (k_H, `motor`: default constant torque) with EA, GA scaled by
    `stretch`."""
    model = F.flick_swimmer(
        n_hook=res[0],
        n_flagellum=res[1],
        n_body=res[2],
        motor=Motor(TORQUE) if motor is None else motor,
        hook_stiffness=F.ConstantStiffness(k_h * TORQUE * HOOK_LENGTH),
    )
    rod = model.rod
    return eqx.tree_at(lambda m: (m.rod.EA, m.rod.GA), model, (rod.EA * stretch, rod.GA * stretch))


def error_shares(model, t, v, h, rtol):
    """Scaled error RMS of one ROS2 trial step of size h from (t, v), as `rosenbrock_solve`
    computes it, and each state group's share of its sum of squares."""
    v = jnp.asarray(v)
    mats = D._mats_of(model, v)
    f0, ft, jm = D._derivs(model, t, v, mats, "coloured")
    lu = jsl.lu_factor(jnp.eye(v.size) - GAMMA * h * jm)
    k1 = jsl.lu_solve(lu, h * f0 + GAMMA * h**2 * ft)
    f1 = D._rhs(model, t + h, v + k1, D._mats_of(model, v + k1))
    k2 = jsl.lu_solve(lu, h * f1 - 2 * k1 - GAMMA * h**2 * ft)
    ynew = v + 1.5 * k1 + 0.5 * k2
    scale = _atol(model, rtol) + rtol * jnp.maximum(jnp.abs(v), jnp.abs(ynew))
    r = np.asarray(jsl.lu_solve(lu, 0.5 * (k1 + k2)) / scale)
    n, nh = D._sizes(model), model.n_hook
    p0 = 8 + 3 * n
    groups = {
        "body position": slice(0, 3),
        "body orientation": slice(3, 7),
        "motor angle": slice(7, 8),
        "hook node positions": slice(8, 8 + 3 * nh),
        "flagellum node positions": slice(8 + 3 * nh, p0),
        "hook node frames": slice(p0, p0 + 4 * nh),
        "flagellum node frames": slice(p0 + 4 * nh, None),
    }
    total = float(np.sum(r**2))
    return float(np.sqrt(np.mean(r**2))), {
        k: float(np.sum(r[s] ** 2)) / total for k, s in groups.items()
    }


def run(model, ts, rtol, dt_max=1e-4, state0=None):
    sol = F.simulate(
        model, ts, tilt=TILT, rtol=rtol, atol=rtol, dt_max=dt_max, max_steps=200_000,
        state0=state0, chunk=ts.size - 1,
    )  # fmt: skip
    ys = sol.ys
    half = ys.shape[0] // 2
    span = (ts[-1] - ts[half]) if ys.shape[0] > 2 else np.nan  # two states: steps only
    return dict(
        steps=sol.num_steps,
        rejected=sol.num_rejected,
        wall=sol.wall_time,
        turns=float(ys[-1, 7] - ys[0, 7]) / (2 * np.pi),
        speed=float(np.linalg.norm(ys[-1, :3] - ys[half, :3])) / span,  # um/s, second half
        rate=float(ys[-1, 7] - ys[half, 7]) / span / (2 * np.pi),  # Hz, second half
        x_end=np.asarray(F.lab_rod(model, jnp.asarray(ys[-1]))[0]),
        ys=ys,
    )


def compiled_run(model, ts, rtol, stepper, state0=None, tilt=TILT, controller=None):
    """(solution, compile s, lab-frame rod nodes at the end) of `simulate` over `ts` at rtol
    = atol, its program compiled first by the same call over a negligible window."""
    kw = dict(state0=state0, tilt=tilt, rtol=rtol, atol=rtol, stepper=stepper,
              controller=controller, chunk=ts.size - 1, max_steps=400_000)  # fmt: skip
    t0 = time.perf_counter()
    F.simulate(model, ts[0] + (ts - ts[0]) * 1e-6, **kw)
    compile_s = time.perf_counter() - t0
    sol = F.simulate(model, ts, **kw)
    return sol, compile_s, np.asarray(F.lab_rod(model, jnp.asarray(sol.ys[-1]))[0])


def method_rows(model, ts, state0=None, tilt=TILT):
    """(label, steps, rejected, wall s, compile s, end error nm) of ROS2 and ROS34PW2 runs
    over `ts` against a ROS34PW2 reference at rtol 1e-7."""
    runs = (("ROS34PW2", "ros34pw2", 1e-7),) + tuple(
        (name, stepper, rtol)
        for rtol in (1e-3, 1e-4, 1e-5)
        for name, stepper in (("ROS2", "reuse"), ("ROS34PW2", "ros34pw2"))
    )
    rows, ref = [], None
    for name, stepper, rtol in runs:
        sol, compile_s, x = compiled_run(model, ts, rtol, stepper, state0, tilt)
        ref = x if ref is None else ref
        err = 1e9 * float(np.max(np.linalg.norm(x - ref, axis=1)))
        label = f"{name}, rtol {rtol:g}" + (" (reference)" if len(rows) == 0 else "")
        rows.append((label, sol.num_steps, sol.num_rejected, sol.wall_time, compile_s, err))
        print(rows[-1], flush=True)
    return rows


def equal_accuracy(rows):
    """One sentence: ROS2 at rtol 1e-5 against the cheapest ROS34PW2 run at least as accurate."""
    ros2 = next(r for r in rows if r[0] == "ROS2, rtol 1e-05")
    w3 = [r for r in rows[1:] if r[0].startswith("ROS34PW2") and r[5] <= ros2[5]]
    if not w3:
        return f"No ROS34PW2 run is as accurate as ROS2 at rtol 1e-5 ({ros2[5]:.2f} nm)."
    best = min(w3, key=lambda r: r[3])
    return (
        f"At ROS2's accuracy at rtol 1e-5 ({ros2[5]:.2f} nm, {ros2[3]:.1f} s), the cheapest "
        f"ROS34PW2 run at least as accurate ({best[0]}: {best[5]:.2f} nm) takes "
        f"{best[3]:.1f} s: {ros2[3] / best[3]:.1f}x less wall time."
    )


def contact_start(res):
    """(the k_H = 0.25 flick's swimmer, its first saved state (0.1 ms saves, ROS2 at rtol
    1e-3) with the steric contact active, and that time)."""
    law = Motor(TORQUE, knee_hz=1700.0, zero_hz=3400.0)  # run_flick's default motor
    flicker = swimmer(res, k_h=0.25, motor=law)
    ts = np.arange(0.0, 15e-3 + 1e-9, 1e-4)

    def touching(t, v):
        return float(contact_energy(flicker, D._x_of(flicker, v))) > 0

    pre = F.simulate(flicker, ts, tilt=0.3, rtol=1e-3, atol=1e-3, chunk=10, stop=touching)
    if not np.isfinite(pre.stop_time):
        raise RuntimeError("the k_H = 0.25 flick never touched within 15 ms")
    return flicker, jnp.asarray(pre.ys[-1]), pre.stop_time


def main_rejections(args):
    res = tuple(args.resolution)
    flicker, v_c, t_c = contact_start(res)
    kinked = eqx.tree_at(lambda m: m.contact_width, flicker, jnp.asarray(0.0))
    ts_c = np.linspace(t_c, t_c + 5e-4, 6)
    ts_f = np.linspace(0.0, args.window, 5)
    forward = swimmer(res)

    def one(model, ts, stepper, rtol, controller, state0=None):
        sol, _, x = compiled_run(model, ts, rtol, stepper, state0, controller=controller)
        print(stepper, rtol, controller, sol.num_steps, sol.num_rejected, flush=True)
        return dict(acc=sol.num_steps, rej=sol.num_rejected, wall=sol.wall_time, x=x)

    refs = {
        w: one(m, ts_c, "ros34pw2", 1e-7, "pi", v_c)
        for w, m in (("kinked", kinked), ("rounded", flicker))
    }
    model_change = 1e9 * float(np.max(np.linalg.norm(refs["rounded"]["x"] - refs["kinked"]["x"],
                                                     axis=1)))  # fmt: skip
    cases = [
        ("ROS34PW2", "ros34pw2", "kinked", "i"),
        ("ROS34PW2", "ros34pw2", "kinked", "pi"),
        ("ROS34PW2", "ros34pw2", "rounded", "i"),
        ("ROS34PW2", "ros34pw2", "rounded", "pi"),
        ("ROS2", "reuse", "kinked", "i"),
        ("ROS2", "reuse", "rounded", "i"),
        ("ROS2", "reuse", "rounded", "pi"),
    ]
    lines = [
        REJECTIONS_HEADER + " (`python benchmarks/flick_steps.py --rejections`)",
        "",
        f"Resolution hook {res[0]}, flagellum {res[1]} segments, body {res[2]} points; rtol = "
        f"atol = 1e-3. Through contact: the k_H = 0.25 flick, 0.5 ms from its first contact "
        f"state (t = {t_c * 1e3:.1f} ms); the penalty's onset kinked (`contact_width` = 0, "
        f"max(0, overlap)) or rounded over {float(flicker.contact_width) * 1e9:g} nm "
        "(`flick.contact_ramp`, the default); the error is the largest node distance at the "
        "end to a ROS34PW2 run at rtol 1e-7 of the same penalty. Wall times compilation "
        "apart, 2 shared cores.",
        "",
        "| stepper | penalty onset | step controller | accepted | rejected | attempts | wall (s) "
        "| error at the end (nm) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    rows = {}
    for name, stepper, onset, ctrl in cases:
        r = one(flicker if onset == "rounded" else kinked, ts_c, stepper, 1e-3, ctrl, v_c)
        err = 1e9 * float(np.max(np.linalg.norm(r["x"] - refs[onset]["x"], axis=1)))
        rows[name, onset, ctrl] = dict(r, err=err)
        lines.append(f"| {name} | {onset} | {ctrl.upper()} | {r['acc']} | {r['rej']} | "
                     f"{r['acc'] + r['rej']} | {r['wall']:.1f} | {err:.2f} |")  # fmt: skip
    old, new = rows["ROS34PW2", "kinked", "i"], rows["ROS34PW2", "rounded", "pi"]
    o2 = rows["ROS2", "kinked", "i"]
    lines += [
        "",
        f"The two penalties' references differ by {model_change:.2f} nm at the end (the "
        "rounding's effect on the motion). Rounded onset and PI control together: "
        f"{old['acc'] + old['rej']} -> {new['acc'] + new['rej']} ROS34PW2 attempts, "
        f"{old['wall'] / new['wall']:.1f}x less wall time. ROS2 at the same rtol (kinked, "
        f"elementary controller) takes {o2['wall'] / new['wall']:.1f}x that wall time, "
        f"{o2['err'] / new['err']:.0f}x less accurate ({o2['err']:.1f} against "
        f"{new['err']:.1f} nm).",
        "",
        f"**Forward run** (k_H = {K_H}, from a {np.degrees(TILT):.1f} deg tilt, first "
        f"{args.window * 1e3:g} ms; no contact)",
        "",
        "| stepper | step controller | accepted | rejected | wall (s) |",
        "|---|---|---|---|---|",
    ]
    for name, stepper in (("ROS2", "reuse"), ("ROS34PW2", "ros34pw2")):
        for ctrl in ("i", "pi"):
            r = one(forward, ts_f, stepper, 1e-3, ctrl)
            lines.append(f"| {name} | {ctrl.upper()} | {r['acc']} | {r['rej']} | "
                         f"{r['wall']:.1f} |")  # fmt: skip
    _replace_section(HERE / "results_flick_steps.md", REJECTIONS_HEADER, lines)
    print("\n".join(lines))


def main_methods(args):
    res = tuple(args.resolution)
    forward = swimmer(res)
    flicker, v_c, t_c = contact_start(res)
    cases = (
        (f"forward run (k_H = {K_H}, from a {np.degrees(TILT):.1f} deg tilt, first "
         f"{args.window * 1e3:g} ms)", forward, np.linspace(0.0, args.window, 5), None),
        (f"through contact (k_H = 0.25 flick, 0.5 ms from its first contact state, t = "
         f"{t_c * 1e3:.1f} ms)", flicker, np.linspace(t_c, t_c + 5e-4, 6), v_c),
    )  # fmt: skip
    lines = [
        METHODS_HEADER + " (`python benchmarks/flick_steps.py --methods`)",
        "",
        f"Resolution hook {res[0]}, flagellum {res[1]} segments, body {res[2]} points; rtol = "
        "atol; the error is the largest node distance (lab frame) at the end to the "
        "reference's; wall times compilation apart, on 2 shared cores (compare within a table).",
    ]
    for title, model, ts_, v0 in cases:
        rows = method_rows(model, ts_, v0)
        lines += [
            "",
            f"**{title}**",
            "",
            "| stepper | accepted steps | rejected | wall (s) | compile (s) | "
            "error at the end (nm) |",
            "|---|---|---|---|---|---|",
        ]
        lines += [f"| {a} | {b} | {c} | {d:.1f} | {e:.1f} | {f:.2f} |" for a, b, c, d, e, f in rows]
        lines += ["", equal_accuracy(rows)]
    _replace_section(HERE / "results_flick_steps.md", METHODS_HEADER, lines)
    print("\n".join(lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, nargs=3, default=list(F.RESOLUTIONS["quick"]))
    ap.add_argument("--window", type=float, default=4e-3, help="s, tables 1 and 3")
    ap.add_argument("--long", type=float, default=20e-3, help="s, table 2")
    ap.add_argument("--methods", action="store_true", help="ROS2 against ROS34PW2 (4.)")
    ap.add_argument("--rejections", action="store_true", help="what makes them reject (5.)")
    args = ap.parse_args()
    if args.methods:
        return main_methods(args)
    if args.rejections:
        return main_rejections(args)
    res = tuple(args.resolution)
    ts = np.linspace(0.0, args.window, 5)
    lines = [
        "# What sets the coupled stepper's step (`python benchmarks/flick_steps.py`)",
        "",
        f"Forward run, k_H = {K_H}, {TORQUE * 1e21:.0f} pN nm, from a {np.degrees(TILT):.1f} deg "
        f"hook tilt; resolution hook {res[0]}, flagellum {res[1]} segments, body {res[2]} points; "
        "ROS2 with the default (reuse) stepper and coloured Jacobian; rtol = atol.",
        "",
        f"**1. Stretch and shear stiffness** (first {args.window * 1e3:g} ms: the tilt's "
        "transient, the hardest part of a forward run)",
        "",
        "| EA, GA | rtol | accepted steps | rejected | steps per motor turn |",
        "|---|---|---|---|---|",
    ]
    base = swimmer(res)
    mid, counts = None, {}
    for stretch in (0.1, 1.0, 10.0):
        model = base if stretch == 1.0 else swimmer(res, stretch)
        for rtol in (1e-3, 1e-4):
            r = run(model, ts, rtol)
            print(f"EA, GA x {stretch}, rtol {rtol}: {r['steps']} ({r['rejected']})", flush=True)
            lines.append(
                f"| {stretch:g} x Table I | {rtol:g} | {r['steps']} | {r['rejected']} | "
                f"{r['steps'] / r['turns']:.0f} |"
            )
            counts[stretch, rtol] = r["steps"]
            if stretch == 1.0 and rtol == 1e-3:
                mid = r
    # 3. the error split at the state after half the window, mean step over the second half
    t_mid, v_mid = ts[2], mid["ys"][2]
    second = run(base, np.array([t_mid, ts[-1]]), 1e-3, state0=jnp.asarray(v_mid))
    h = (ts[-1] - t_mid) / second["steps"]
    rms, shares = error_shares(base, t_mid, v_mid, h, 1e-3)
    # 2. the step cap over the long window against a tight reference
    tl = np.linspace(0.0, args.long, 11)
    ref = run(base, tl, 1e-5)
    rows = [("rtol 1e-5, dt_max 1e-4 s (reference)", ref)]
    for label, rtol, cap in (
        ("rtol 1e-3, dt_max 1e-4 s (default)", 1e-3, 1e-4),
        ("rtol 1e-3, no dt_max", 1e-3, np.inf),
        ("rtol 1e-4, dt_max 1e-4 s", 1e-4, 1e-4),
        ("rtol 1e-4, no dt_max", 1e-4, np.inf),
    ):
        rows.append((label, run(base, tl, rtol, dt_max=min(cap, 1.0))))
        print(label, rows[-1][1]["steps"], flush=True)
    lines += [
        "",
        "Step count against Table I's EA, GA: "
        + "; ".join(
            f"rtol {rt:g}: {counts[0.1, rt] / counts[1.0, rt] - 1:+.0%} at 0.1 x, "
            f"{counts[10.0, rt] / counts[1.0, rt] - 1:+.0%} at 10 x"
            for rt in (1e-3, 1e-4)
        )
        + " (a step bounded by the stretch and shear modes, whose rates are proportional to EA "
        "and GA in this overdamped rod, would shrink 10x at 10 x; the W-method is L-stable and "
        "its error estimate filtered, W^-1 e).",
        "",
        f"**2. The step cap** (`dt_max`), {args.long * 1e3:g} ms; speed and motor rate over "
        "the second half",
        "",
        "| setting | accepted steps | rejected | steps per motor turn | speed (um/s) | "
        "motor rate (Hz) | speed vs reference | motor rate vs reference | "
        "max node distance to the reference at the end (nm) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, r in rows:
        d = 1e9 * float(np.max(np.linalg.norm(r["x_end"] - ref["x_end"], axis=1)))
        lines.append(
            f"| {label} | {r['steps']} | {r['rejected']} | {r['steps'] / r['turns']:.0f} | "
            f"{r['speed']:.4f} | {r['rate']:.2f} | {r['speed'] / ref['speed'] - 1:+.1e} | "
            f"{r['rate'] / ref['rate'] - 1:+.1e} | {d:.1f} |"
        )
    lines += [
        "",
        f"**3. The error estimate of one trial step by state component** (state at "
        f"t = {t_mid * 1e3:g} ms, h = {h * 1e6:.1f} us = the mean accepted step from there at "
        f"rtol 1e-3; scaled error RMS {rms:.2f})",
        "",
        "| state component | share of the scaled error's sum of squares |",
        "|---|---|",
    ]
    lines += [f"| {k} | {v:.3f} |" for k, v in shares.items()]
    top = max(shares, key=shares.get)
    lines += ["", f"Largest share: {top} ({shares[top]:.0%}).", ""]
    path = HERE / "results_flick_steps.md"
    kept = path.read_text().split(METHODS_HEADER, 1) if path.exists() else [""]
    tail = METHODS_HEADER + kept[1] if len(kept) == 2 else ""
    path.write_text("\n".join(lines) + ("\n" + tail if tail else ""))
    print("\n".join(lines))


if __name__ == "__main__":
    jax.config.update("jax_enable_x64", True)
    main()
