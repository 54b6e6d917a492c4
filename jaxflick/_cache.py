"""On-disk cache of expensive arrays (resistance matrices, sweeps), keyed by parameter hash.

An entry is an `.npz` holding the arrays, the key's JSON text and a SHA-256 checksum of the
array bytes. A missing, stale (key mismatch) or corrupt (checksum mismatch, unreadable) entry
is recomputed and rewritten; nothing is trusted silently.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

__all__ = ["cache_dir", "cached_arrays", "key_hash", "read_entry", "write_entry"]


def cache_dir() -> Path:
    """The cache folder: $JAXFLICK_CACHE, else ~/.cache/jaxflick."""
    root = os.environ.get("JAXFLICK_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "jaxflick"


def _canonical(key: dict) -> str:
    def conv(v):
        if isinstance(v, dict):
            return {str(k): conv(x) for k, x in sorted(v.items())}
        if isinstance(v, list | tuple):
            return [conv(x) for x in v]
        if hasattr(v, "shape") or isinstance(v, float | int | np.floating | np.integer):
            a = np.asarray(v)
            return a.tolist() if a.ndim else repr(float(a)) if a.dtype.kind == "f" else a.item()
        return v

    return json.dumps(conv(key), sort_keys=True)


def key_hash(key: dict) -> str:
    """SHA-256 (hex, 20 chars) of the canonical JSON of `key`."""
    return hashlib.sha256(_canonical(key).encode()).hexdigest()[:20]


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def cached_arrays(
    name: str,
    key: dict,
    compute: Callable[[], dict[str, np.ndarray]],
    *,
    directory: Path | None = None,
    enabled: bool = True,
) -> dict[str, np.ndarray]:
    """Return `compute()`'s arrays, from the cache when a valid entry for `key` exists.

    **Arguments:** `name` (a file-name prefix), `key` (every parameter that determines the
    result), `compute` (returns a dict of arrays), `directory` (default `cache_dir()`),
    `enabled` (False always recomputes and writes nothing).
    """
    if not enabled:
        return {k: np.asarray(v) for k, v in compute().items()}
    directory = Path(directory) if directory is not None else cache_dir()
    text = _canonical(key)
    path = directory / f"{name}-{key_hash(key)}.npz"
    if path.exists():
        try:
            with np.load(path, allow_pickle=False) as data:
                stored_key = str(data["__key__"])
                stored_sum = str(data["__checksum__"])
                arrays = {k: data[k] for k in data.files if not k.startswith("__")}
            if stored_key == text and stored_sum == _checksum(arrays):
                return arrays
        except Exception:  # unreadable or truncated file: recompute below
            pass
    arrays = {k: np.asarray(v) for k, v in compute().items()}
    directory.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, __key__=np.asarray(text), __checksum__=np.asarray(_checksum(arrays)), **arrays)
    os.replace(tmp, path)
    return arrays


def read_entry(path: Path, key: dict) -> dict[str, np.ndarray] | None:
    """The arrays of the entry at `path` when it holds `key` and its checksum matches, else
    None (missing, stale, corrupt or unreadable). The format is that of `cached_arrays`."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            stored_key = str(data["__key__"])
            stored_sum = str(data["__checksum__"])
            arrays = {k: data[k] for k in data.files if not k.startswith("__")}
    except Exception:  # unreadable or truncated file: treated as missing
        return None
    if stored_key != _canonical(key) or stored_sum != _checksum(arrays):
        return None
    return arrays


def write_entry(path: Path, key: dict, arrays: dict[str, np.ndarray]) -> None:
    """Write `arrays` with `key` and their checksum to `path` atomically (temp file, rename)."""
    path = Path(path)
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
    meta = {"__key__": np.asarray(_canonical(key)), "__checksum__": np.asarray(_checksum(arrays))}
    np.savez(tmp, **meta, **arrays)
    os.replace(tmp, path)
