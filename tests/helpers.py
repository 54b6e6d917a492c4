"""Shared test helpers: tree comparison, central finite differences, the study helix."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np


def tree_allclose(x, y, *, rtol=1e-8, atol=1e-12) -> bool:
    """True when two pytrees have the same structure and all leaves are close."""
    lx, tx = jax.tree_util.tree_flatten(x)
    ly, ty = jax.tree_util.tree_flatten(y)
    if tx != ty:
        return False
    return all(np.allclose(a, b, rtol=rtol, atol=atol) for a, b in zip(lx, ly))


def central_difference(f, x, *, rel_step=None):
    """Central finite-difference derivative of scalar-input `f` at `x`.

    Step h = sqrt(eps64)^(2/3)-ish scaled by |x| (default cbrt(eps) * max(|x|, 1)), which
    balances truncation (O(h^2)) and round-off (O(eps/h)) errors for a central difference.
    Works for array-valued `f` (returns an array of the same shape).
    """
    x = float(x)
    eps = np.finfo(np.float64).eps
    h = (rel_step if rel_step is not None else eps ** (1 / 3)) * max(abs(x), 1e-300)
    if x == 0.0:
        h = eps ** (1 / 3)
    fp = np.asarray(f(x + h))
    fm = np.asarray(f(x - h))
    return (fp - fm) / (2 * h)


def fd_jvp(f, x, v, *, rel_step=None):
    """Central finite-difference directional derivative of `f` at array `x` along `v`."""
    x = jnp.asarray(x, dtype=jnp.float64)
    v = jnp.asarray(v, dtype=jnp.float64)
    eps = np.finfo(np.float64).eps
    scale = max(float(jnp.linalg.norm(x)), 1.0) / max(float(jnp.linalg.norm(v)), 1e-300)
    h = (rel_step if rel_step is not None else eps ** (1 / 3)) * scale
    return (np.asarray(f(x + h * v)) - np.asarray(f(x - h * v))) / (2 * h)


def convergence_order(step_sizes, errors) -> float:
    """Least-squares slope of log(error) against log(step size): the observed order."""
    slope, _ = np.polyfit(np.log(np.asarray(step_sizes)), np.log(np.asarray(errors)), 1)
    return float(slope)


def run_notebook(path, *, timeout=600):
    """Execute a notebook top to bottom with small sizes (JAXFLICK_QUICK=1); raise on error.

    Returns the executed notebook node so a test can inspect outputs.
    """
    import os
    from pathlib import Path

    import nbformat
    from nbclient import NotebookClient

    path = Path(path)
    nb = nbformat.read(path, as_version=4)
    old = os.environ.get("JAXFLICK_QUICK")
    os.environ["JAXFLICK_QUICK"] = "1"
    try:
        NotebookClient(
            nb,
            timeout=timeout,
            kernel_name="python3",
            resources={"metadata": {"path": str(path.parent)}},
        ).execute()
    finally:
        if old is None:
            os.environ.pop("JAXFLICK_QUICK", None)
        else:
            os.environ["JAXFLICK_QUICK"] = old
    return nb


def notebook_text(nb) -> str:
    """All text and text/plain outputs of an executed notebook, joined by newlines."""
    out = []
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            out.append(o.get("text", ""))
            out.append(str(o.get("data", {}).get("text/plain", "")))
    return "\n".join(out)


def rod_stiffness_symbol(k, ds, ei, ga):
    """K(k) (2, 2) per unit length of the discrete rod (ds = 0: the continuum, a = ik, b = 1)."""
    if ds == 0:
        a, b = 1j * k, 1.0 + 0j
    else:
        a, b = (np.exp(1j * k * ds) - 1) / ds, (1 + np.exp(1j * k * ds)) / 2
    return np.array(
        [
            [ga * abs(a) ** 2, -ga * np.conj(a) * b],
            [-ga * np.conj(b) * a, ga * abs(b) ** 2 + ei * abs(a) ** 2],
        ]
    )


def host_callbacks(fn, *args) -> int:
    """Number of host callbacks (Python callbacks from the compiled code: eqx.error_if,
    pure_callback, debug prints) in the program `jax.jit(fn)(*args)` lowers to. A program
    with any is never written to JAX's persistent compilation cache, so every new process
    recompiles it. Counted in the lowered module: some library primitives (lineax's linear
    solve) only add theirs when lowered."""
    text = jax.jit(fn).lower(*args).as_text()
    return text.count("python_cpu_callback")


# The untapered left-handed helix of the regularization study (benchmarks/helix.py), along +x:
# helix radius R = 1 um, filament radius 0.063 R, axial length 20.6 R, pitch 9.81 R.
STUDY_R = 1e-6
STUDY_PITCH, STUDY_AXIAL, STUDY_A = 9.81 * STUDY_R, 20.6 * STUDY_R, 0.063 * STUDY_R
_STUDY_K = 2 * np.pi / STUDY_PITCH
STUDY_LENGTH = STUDY_AXIAL * np.sqrt(1 + (_STUDY_K * STUDY_R) ** 2)  # contour length


def study_helix(s):
    """Centreline point (3,) of the study helix at arclength `s` (traceable)."""
    x = s * STUDY_AXIAL / STUDY_LENGTH
    return jnp.stack([x, STUDY_R * jnp.cos(_STUDY_K * x), -STUDY_R * jnp.sin(_STUDY_K * x)])
