"""Input validation at the Python boundary (before tracing).

Checks are skipped for traced values: inside `jit`/`grad`/`vmap` a parameter is abstract and
its value cannot be inspected. Value-dependent failures inside traced code use `eqx.error_if`.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np


def is_concrete(value) -> bool:
    """True when `value` holds concrete numbers (not a JAX tracer)."""
    leaves = jax.tree_util.tree_leaves(value)
    return not any(isinstance(leaf, jax.core.Tracer) for leaf in leaves)


def check_range(
    name: str,
    value,
    *,
    low: float = 0.0,
    high: float = math.inf,
    low_inclusive: bool = False,
    high_inclusive: bool = True,
    unit: str = "",
):
    """Raise `ValueError` unless every entry of `value` is finite and inside (low, high].

    The message names the argument, the offending value and the valid range.
    """
    if not is_concrete(value):
        return value
    arr = np.asarray(value, dtype=float)
    lo_ok = arr >= low if low_inclusive else arr > low
    hi_ok = arr <= high if high_inclusive else arr < high
    ok = np.isfinite(arr) & lo_ok & hi_ok
    if not np.all(ok):
        bad = arr[~ok] if arr.ndim else arr
        lb = "[" if low_inclusive else "("
        hb = "]" if high_inclusive else ")"
        u = f" {unit}" if unit else ""
        shown = float(np.ravel(bad)[0])
        raise ValueError(
            f"{name} = {shown!r}{u} is invalid: it must be finite and in {lb}{low}, {high}{hb}{u}"
        )
    return value


def check_shape(name: str, value, shape: tuple[int | None, ...]):
    """Raise `ValueError` unless `value` has `shape` (None matches any size)."""
    got = np.shape(value)
    if len(got) != len(shape) or any(s is not None and s != g for s, g in zip(shape, got)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} has shape {got}; expected shape {want}")
    return value


def check_finite(name: str, value):
    """Raise `ValueError` if any entry of `value` is NaN or infinite."""
    if is_concrete(value) and not np.all(np.isfinite(np.asarray(value, dtype=float))):
        raise ValueError(f"{name} contains non-finite values (NaN or inf); all must be finite")
    return value


def raise_on_result(value, result, reasons, where: str, hint: str = ""):
    """Raise `RuntimeError` naming the reason when an int `result` code (0 successful) fails.

    The compiled solvers return codes instead of raising inside the program (a host callback
    would keep the program out of JAX's persistent compilation cache), and the check runs
    here, in Python. Under a transformation (traced `result`) it falls back to
    `eqx.branched_error_if` in the caller's program. `reasons[i]` is the text of code i.
    **Returns:** `value`.
    """
    if is_concrete(result):
        codes = np.atleast_1d(np.asarray(result))
        bad = codes[codes != 0]
        if bad.size:
            tail = f" ({hint})" if hint else ""
            raise RuntimeError(f"{where}: {reasons[int(bad[0])]}{tail}")
        return value
    code = jnp.max(jnp.asarray(result))  # the highest code of a batch
    return eqx.branched_error_if(value, code != 0, code, [f"{where}: {r}" for r in reasons])
