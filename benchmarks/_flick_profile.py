"""Profile of one ROS2 step of `flick.simulate` for benchmarks/flick.py (`--profile`): each
jitted piece timed apart on the same state (module doc of flick.py, 3)."""

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np

from jaxflick import flick as F
from jaxflick.flick import _dynamics as D
from jaxflick.flick._model import contact_energy
from jaxflick.rod._stepper import GAMMA

PROFILE_HEADER = "## Profile of one step"


def _timed(f, *args, reps=5):
    """(first call incl. compile, median of `reps` warm calls) in seconds."""
    t = time.perf_counter()
    jax.block_until_ready(f(*args))
    first = time.perf_counter() - t
    runs = []
    for _ in range(reps):
        t = time.perf_counter()
        jax.block_until_ready(f(*args))
        runs.append(time.perf_counter() - t)
    return first, float(np.median(runs))


@eqx.filter_jit
def _j_hydro(model, v):
    return F.hydro_matrices(model, D._x_of(model, v))


@eqx.filter_jit
def _j_elastic(model, t, v):
    return D._elastic_loads(model, t, v)


@eqx.filter_jit
def _j_elastic_jac(model, t, v):
    return D.elastic_jacobian(model, t, v)


@eqx.filter_jit
def _j_rhs_frozen(model, t, v, mats):
    return D._rhs(model, t, v, mats)


@eqx.filter_jit
def _j_derivs(model, t, v, mats):
    return D._derivs(model, t, v, mats, "coloured")


@jax.jit
def _j_lu(jm, h):
    return jsl.lu_factor(jnp.eye(jm.shape[0]) - GAMMA * h * jm)


@jax.jit
def _j_solve(lu, b):
    return jsl.lu_solve(lu, b)


def profile(model, v, t, window, n_save, reps=5):
    """Time the pieces of one step of the default stepper (matrices once per attempted step,
    at its stage point, reused for f, df/dt and the coloured J at the accepted state) at
    state v, then run `window` s from v (module doc, 3)."""
    t = jnp.asarray(t)
    mats = _j_hydro(model, v)
    _, _, jm = _j_derivs(model, t, v, mats)
    lu = _j_lu(jm, jnp.asarray(1e-5))
    b = jnp.ones(v.shape[0])
    pieces = dict(
        hydro=_timed(_j_hydro, model, v, reps=reps),
        elastic=_timed(_j_elastic, model, t, v, reps=reps),
        elastic_jac=_timed(_j_elastic_jac, model, t, v, reps=reps),
        rhs_frozen=_timed(_j_rhs_frozen, model, t, v, mats, reps=reps),
        derivs=_timed(_j_derivs, model, t, v, mats, reps=reps),
        lu=_timed(_j_lu, jm, jnp.asarray(1e-5), reps=reps),
        solve=_timed(_j_solve, lu, b, reps=reps),
    )
    w = {k: p[1] for k, p in pieces.items()}
    # one trial step: the matrices and f at the stage point, the W-matrix, 3 solves
    attempt = w["hydro"] + w["rhs_frozen"] + w["lu"] + 3 * w["solve"]
    ts = float(t) + np.linspace(0.0, window, n_save)
    F.simulate(model, ts[:2], state0=v, chunk=1)  # compile the integrator once
    tc = time.perf_counter()
    sol = F.simulate(model, ts, state0=v, chunk=1)
    wall = time.perf_counter() - tc
    turns = float(sol.ys[-1, 7] - sol.ys[0, 7]) / (2 * np.pi)
    compute = sol.num_steps * (attempt + w["derivs"]) + sol.num_rejected * attempt
    return dict(
        pieces=pieces,
        attempt=attempt,
        n=int(v.shape[0]),
        steps=sol.num_steps,
        rejected=sol.num_rejected,
        turns=turns,
        wall=wall,
        compute=compute,
        window=window,
        contact=float(contact_energy(model, D._x_of(model, jnp.asarray(v)))),
    )


def profile_lines(title, p):
    pc, w = p["pieces"], {k: v[1] for k, v in p["pieces"].items()}
    step = p["attempt"] + w["derivs"]
    per = p["wall"] / max(p["steps"], 1)
    rows = [
        ("hydrodynamic matrices (`hydro_matrices`, once per trial step)", "hydro"),
        ("elastic + contact loads", "elastic"),
        ("their coloured Jacobian (elastic part, `elastic_jacobian`)", "elastic_jac"),
        ("right-hand side, matrices given (joint solve, velocities)", "rhs_frozen"),
        ("f, df/dt, coloured J at an accepted step, matrices reused (`_derivs`)", "derivs"),
        (f"LU of the W-matrix ({p['n']} x {p['n']})", "lu"),
        ("one LU solve (3 per trial step)", "solve"),
    ]
    out = [
        f"**{title}** ({p['n']} state variables; contact energy at the start {p['contact']:.2e} J)",
        "",
        "| piece of one step | warm (ms) | first call incl. compile (s) | share of a step |",
        "|---|---|---|---|",
    ]
    share = dict(
        hydro=w["hydro"],
        elastic=None,
        elastic_jac=None,
        rhs_frozen=w["rhs_frozen"],
        derivs=w["derivs"],
        lu=w["lu"],
        solve=3 * w["solve"],
    )
    for name, k in rows:
        sh = share[k]
        out.append(
            f"| {name} | {1e3 * w[k]:.2f} | {pc[k][0]:.1f} | "
            + (f"{100 * sh / step:.0f}% |" if sh is not None else "(inside the rows below) |")
        )
    out += [
        "",
        f"Run of {1e3 * p['window']:.2f} ms from this state: {p['steps']} accepted steps, "
        f"{p['rejected']} rejected, {p['turns']:.2f} motor turns "
        f"({p['steps'] / max(p['turns'], 1e-9):.0f} steps per turn); "
        f"wall {p['wall']:.1f} s = {1e3 * per:.0f} ms per accepted step against "
        f"{1e3 * step:.0f} ms for its pieces (trial step {1e3 * p['attempt']:.0f} ms + "
        f"`_derivs` {1e3 * w['derivs']:.0f} ms; rejections add "
        f"{1e3 * p['rejected'] * p['attempt'] / max(p['steps'], 1):.0f} ms per step); "
        f"loop and Python overhead {100 * (1 - p['compute'] / p['wall']):.0f}% of the wall "
        "time (negative: the fused loop is faster than its pieces timed apart).",
        "",
    ]
    return out
