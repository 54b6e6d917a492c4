"""PyElastica's side of benchmarks/peers.py: the local drag as a numba forcing, the spun base,
the rod set-up with Table I's stiffness, the timed runs and the step search (module doc of
peers.py)."""

import time

import elastica as ea
import numba
import numpy as np
from _peers_problem import EI, EZ, FL, GA, OMEGA, PE, UF, UL, UM_, UT, A, L, arc_nodes, tip_coords

from jaxflick import geometry
from jaxflick import rod as R


@numba.njit(cache=True)
def _pe_drag(pos, vel, omega, dirs, lnode, lelem, zpar, zperp, ztilt, zrot, fext, text, acc, dt):
    """Local drag on PyElastica's nodes (lab frame) and elements (material frame); adds the
    fluid's force and torque about the origin on the rod, times dt, to acc[0:6]."""
    nn = pos.shape[1]
    for k in range(nn):
        if k == 0:
            a, b = 0, 1
        elif k == nn - 1:
            a, b = nn - 2, nn - 1
        else:
            a, b = k - 1, k + 1
        t0 = pos[0, b] - pos[0, a]
        t1 = pos[1, b] - pos[1, a]
        t2 = pos[2, b] - pos[2, a]
        nt = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        t0, t1, t2 = t0 / nt, t1 / nt, t2 / nt
        v0, v1, v2 = vel[0, k], vel[1, k], vel[2, k]
        vt = t0 * v0 + t1 * v1 + t2 * v2
        lk = lnode[k]
        f0 = -lk * (zpar * vt * t0 + zperp * (v0 - vt * t0))
        f1 = -lk * (zpar * vt * t1 + zperp * (v1 - vt * t1))
        f2 = -lk * (zpar * vt * t2 + zperp * (v2 - vt * t2))
        fext[0, k] += f0
        fext[1, k] += f1
        fext[2, k] += f2
        x0, x1, x2 = pos[0, k], pos[1, k], pos[2, k]
        acc[0] += f0 * dt
        acc[1] += f1 * dt
        acc[2] += f2 * dt
        acc[3] += (x1 * f2 - x2 * f1) * dt
        acc[4] += (x2 * f0 - x0 * f2) * dt
        acc[5] += (x0 * f1 - x1 * f0) * dt
    for e in range(pos.shape[1] - 1):
        le = lelem[e]
        c_perp = ztilt * le
        m0 = -c_perp * omega[0, e]
        m1 = -c_perp * omega[1, e]
        m2 = -zrot * le * omega[2, e]
        text[0, e] += m0
        text[1, e] += m1
        text[2, e] += m2
        for i in range(3):  # lab components: sum_j m_j d_j
            acc[3 + i] += (m0 * dirs[0, i, e] + m1 * dirs[1, i, e] + m2 * dirs[2, i, e]) * dt


class _LocalDrag(ea.NoForces):
    """Resistive-force drag (the same model as jaxflick.rod.LocalDragCoupling)."""

    def __init__(self, lnode, lelem, dt, acc, tilt):
        super().__init__()
        self.lnode, self.lelem, self.dt, self.acc, self.tilt = lnode, lelem, dt, acc, tilt

    def apply_forces(self, system, time=np.float64(0.0)):
        _pe_drag(
            system.position_collection,
            system.velocity_collection,
            system.omega_collection,
            system.director_collection,
            self.lnode,
            self.lelem,
            PE["ZPAR"],
            PE["ZPERP"],
            PE["ZROT"] * self.tilt,
            PE["ZROT"],
            system.external_forces,
            system.external_torques,
            self.acc,
            self.dt,
        )

    def apply_torques(self, system, time=np.float64(0.0)):
        pass  # applied with the forces (one pass over the rod)


def _rot_x(th):
    c, s = np.cos(th), np.sin(th)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


class _SpinBase(ea.ConstraintBase):
    """First node fixed at its start, first element's frame spun about e_x at `omega`."""

    def __init__(self, x0, q0, omega, **kwargs):
        super().__init__(**kwargs)
        self.x0, self.q0, self.omega = x0, q0, omega

    def constrain_values(self, system, time):
        system.position_collection[:, 0] = self.x0
        system.director_collection[..., 0] = self.q0 @ _rot_x(self.omega * time).T

    def constrain_rates(self, system, time):
        system.velocity_collection[:, 0] = 0.0
        system.omega_collection[:, 0] = system.director_collection[..., 0] @ np.array(
            [self.omega, 0.0, 0.0]
        )


class _Sim(ea.BaseSystemCollection, ea.Constraints, ea.Forcing):
    pass


def _pe_rod(pos, dirs, density, stress_free_shape):
    """CosseratRod through the given nodes (3, n+1) m and element directors (3, 3, n), density
    in kg/m^3 (converted to PyElastica's units here)."""
    n = pos.shape[1] - 1
    pos = pos / UL
    i0 = np.pi * PE["A"] ** 4 / 4
    rod = ea.CosseratRod.straight_rod(
        n,
        pos[:, 0],
        dirs[2, :, 0],
        dirs[0, :, 0],
        PE["L"],
        PE["A"],
        density / (UM_ / UL**3),
        youngs_modulus=PE["EI"] / i0,
        shear_modulus=PE["GJ"] / (2 * i0),
        position=pos,
        directors=dirs,
    )
    rod.shear_matrix[:] = 0.0
    rod.bend_matrix[:] = 0.0
    for i, v in enumerate((PE["GA"], PE["GA"], PE["EA"])):
        rod.shear_matrix[i, i, :] = v
    for i, v in enumerate((PE["EI"], PE["EI"], PE["GJ"])):
        rod.bend_matrix[i, i, :] = v
    if stress_free_shape:
        rod.rest_sigma[:] = rod.sigma
        rod.rest_kappa[:] = rod.kappa
    return rod


def pe_relax_setup(n, density):
    x, phi = arc_nodes(n)
    pe = 0.5 * (phi[1:] + phi[:-1])
    d3 = np.stack([np.cos(pe), np.sin(pe), 0 * pe])
    d1 = np.broadcast_to(EZ[:, None], d3.shape)
    d2 = np.cross(d3.T, d1.T).T
    dirs = np.stack([d1, d2, d3])
    return _pe_rod(x.T.copy(), dirs.copy(), density, False)


def pe_spin_setup(n, density):
    jr = R.helix_rod(FL, n)
    x = np.asarray(jr.x_ref)
    qh = geometry.nlerp(jr.q_ref[:-1], jr.q_ref[1:], 0.5)
    dh = np.asarray(geometry.qmat(qh))  # (n, 3, 3) columns d1 d2 d3
    d3 = x[1:] - x[:-1]
    d3 /= np.linalg.norm(d3, axis=1, keepdims=True)
    d1 = dh[:, :, 0] - np.sum(dh[:, :, 0] * d3, 1, keepdims=True) * d3
    d1 /= np.linalg.norm(d1, axis=1, keepdims=True)
    d2 = np.cross(d3, d1)
    dirs = np.stack([d1.T, d2.T, d3.T])
    return _pe_rod(x.T.copy(), dirs.copy(), density, True)


def _pe_lengths(rod):
    le = np.asarray(rod.rest_lengths, dtype=float).copy()
    ln = np.zeros(le.size + 1)
    ln[:-1] += 0.5 * le
    ln[1:] += 0.5 * le
    return ln, le


def pe_run(
    rod,
    dt,
    t_end,
    save_every_t=None,
    spin=False,
    budget=np.inf,
    probe_steps=None,
    tilt=1.0,
    ref_tip=None,
    tol=np.inf,
):
    """Integrate with PositionVerlet (dt, t_end, save_every_t in s). Returns dict: xs (saved
    nodes (T, n+1, 3), m), steps, planned, wall_s, first_s (first 20 steps: numba compile or
    cache load), per_step_s (after those), stable, capped, dt (s), acc_mean (mean force (N)
    and torque about the origin (N m) of the fluid on the rod), t (s reached)."""
    if save_every_t is not None:
        m = max(1, int(round(save_every_t / dt)))
        dt = save_every_t / m
    else:
        m = None
    n_steps = int(round(t_end / dt)) if probe_steps is None else int(probe_steps)
    dtp = dt / UT
    acc = np.zeros(6)
    sim = _Sim()
    sim.append(rod)
    ln, le = _pe_lengths(rod)
    sim.add_forcing_to(rod).using(_LocalDrag, ln, le, dtp, acc, tilt)
    if spin:
        sim.constrain(rod).using(
            _SpinBase,
            constrained_position_idx=(0,),
            constrained_director_idx=(0,),
            omega=OMEGA * UT,
        )
    sim.finalize()
    stepper = ea.PositionVerlet()
    xs = [rod.position_collection.T * UL]
    t = np.float64(0.0)
    t0 = time.perf_counter()
    first, t_first = 0.0, t0
    stable, capped, accurate = True, False, True
    scale_d = float(ref_tip[0, 1]) if ref_tip is not None else 1.0
    x_scale = 10 * PE["L"]
    i = -1
    for i in range(n_steps):
        t = stepper.step(sim, t, dtp)
        if i == 19:
            t_first = time.perf_counter()
            first = t_first - t0
        if m is not None and (i + 1) % m == 0:
            xs.append(rod.position_collection.T * UL)
            if ref_tip is not None:
                k = len(xs) - 1
                e = np.linalg.norm(tip_coords(xs[-1][None])[0] - ref_tip[k]) / scale_d
                if not np.isfinite(e) or e > tol:
                    accurate = False
                    break
        if (i + 1) % 500 == 0 or i == n_steps - 1:
            pc = rod.position_collection
            if not np.all(np.isfinite(pc)) or np.max(np.abs(pc)) > x_scale:
                stable = False
                break
            if time.perf_counter() - t0 > budget:
                capped = True
                break
    wall = time.perf_counter() - t0
    done = i + 1
    per_step = (time.perf_counter() - t_first) / (done - 20) if done > 20 else np.nan
    tt = float(t) * UT
    scale = np.array([UF] * 3 + [UF * UL] * 3) / (UT * max(float(t), 1e-300))
    return dict(
        xs=np.asarray(xs),
        steps=done,
        planned=n_steps,
        wall_s=wall,
        first_s=first,
        per_step_s=per_step,
        stable=stable,
        capped=capped,
        accurate=accurate,
        dt=dt,
        acc_mean=acc * UT * scale,
        t=tt,
    )


def pe_dt_stability_bound(n, rho):
    """2 / omega_max: omega_max^2 ~ (4 EI / ds^2 + GA) / (rho I), the frame-rotation mode."""
    return 2 * np.sqrt(rho * np.pi * A**4 / 4 / (4 * EI / (L / n) ** 2 + GA))


def pe_search_dt(n, rho, t1, nsave, ref_tip, budget, tol=0.01, iters=4):
    """Largest dt (bisection in log dt) whose full Problem 1 run stays within `tol` of the
    reference at every save (a run is stopped as soon as it leaves it). Returns (best run or
    None, list of (dt, outcome))."""
    tried = []

    def run(dt):
        r = pe_run(
            pe_relax_setup(n, rho),
            dt,
            t1,
            save_every_t=t1 / (nsave - 1),
            budget=budget,
            ref_tip=ref_tip,
            tol=tol,
        )
        ok = r["stable"] and r["accurate"] and not r["capped"]
        out = "ok" if ok else ("capped" if r["capped"] else "unstable or > 1%")
        tried.append((r["dt"], out))
        return ok, r

    hi = pe_dt_stability_bound(n, rho) * 1.5
    lo = hi / 6
    ok, best = run(lo)
    k = 0
    while not ok and k < 2 and not best["capped"]:
        hi, lo = lo, lo / 3
        ok, best = run(lo)
        k += 1
    if not ok:
        return None, tried
    for _ in range(iters):
        mid = np.sqrt(lo * hi)
        ok, r = run(mid)
        if ok:
            lo, best = mid, r
        else:
            hi = mid
    return best, tried
