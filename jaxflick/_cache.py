"""On-disk caches: expensive arrays keyed by their inputs and the code, and JAX's compiled code.

An array entry is an `.npz` holding the arrays, the key's JSON text and a SHA-256 checksum of
the array bytes. Its key is the caller's inputs plus `code_hash()`, a hash of the package's
source, so an entry written by other code is never served: after an upgrade or an edit it is
recomputed (the old file stays until `cache_clear(stale_only=True)` or `jaxflick cache clear`
removes it). A corrupt entry (unreadable, or checksum mismatch) is reported with a warning and
recomputed. A failed write (read-only folder, full disk) is reported with a warning and the
computed arrays are still returned, so nothing computed is lost.

JAX's persistent compilation cache lives in `compilation_cache_dir()`; `jaxflick` enables it
at import (see `enable_compilation_cache`), so a second process skips recompiling.

Environment: `JAXFLICK_CACHE` (the cache folder, default `~/.cache/jaxflick`);
`JAXFLICK_COMPILATION_CACHE` (a folder for compiled code, default `<cache>/xla`; `off`
disables it). A compilation cache folder the user gave JAX itself (`JAX_COMPILATION_CACHE_DIR`
or `jax.config`) is left as it is.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import re
import shutil
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np

__all__ = [
    "CacheInfo",
    "cache_clear",
    "cache_dir",
    "cache_info",
    "cached_arrays",
    "code_hash",
    "compilation_cache_dir",
    "enable_compilation_cache",
    "entry_path",
    "key_hash",
    "read_entry",
    "write_entry",
]

_PACKAGE = Path(__file__).resolve().parent
_OFF = ("0", "off", "false", "no", "none", "")


def cache_dir() -> Path:
    """The cache folder: $JAXFLICK_CACHE, else ~/.cache/jaxflick."""
    root = os.environ.get("JAXFLICK_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "jaxflick"


def compilation_cache_dir() -> Path | None:
    """Folder of JAX's persistent compilation cache, or None when disabled (see module doc)."""
    value = os.environ.get("JAXFLICK_COMPILATION_CACHE")
    if value is None:
        return cache_dir() / "xla"
    return None if value.strip().lower() in _OFF else Path(value)


def enable_compilation_cache() -> Path | None:
    """Point JAX's persistent compilation cache at `compilation_cache_dir()`.

    Every compilation is stored, also the many small programs of eager (op-by-op) code,
    which together take seconds to compile and milliseconds to load; JAX keys entries by the
    program, the compiler flags and its own version, so a stale executable is never loaded.
    Does nothing when disabled, or when a folder was already configured for JAX by the user.

    **Returns:** the folder in use, or None.
    """
    import jax

    current = jax.config.jax_compilation_cache_dir
    if current:
        return Path(current)
    folder = compilation_cache_dir()
    if folder is None:
        return None
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
    return folder


@functools.cache
def code_hash() -> str:
    """SHA-256 (hex, 16 chars) of every source and data file of the installed package."""
    h = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*")):
        if path.is_file() and path.suffix in (".py", ".csv") and "__pycache__" not in path.parts:
            h.update(str(path.relative_to(_PACKAGE)).encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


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


def _full_key(key: dict) -> dict:
    return {"inputs": key, "code": code_hash()}


def entry_path(name: str, key: dict, directory: Path | None = None) -> Path:
    """The file that holds (or would hold) the entry `name` for inputs `key`."""
    directory = Path(directory) if directory is not None else cache_dir()
    return directory / f"{name}-{key_hash(_full_key(key))}.npz"


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _read(path: Path, text: str) -> dict[str, np.ndarray] | None:
    """The arrays of a valid entry at `path`, None if absent; warns on a corrupt one."""
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            stored_key = str(data["__key__"])
            stored_sum = str(data["__checksum__"])
            arrays = {k: data[k] for k in data.files if not k.startswith("__")}
    except Exception as err:  # unreadable or truncated file
        warnings.warn(f"cache entry {path} is unreadable ({err!r}); recomputing", stacklevel=3)
        return None
    if stored_key != text:
        return None  # a hash collision of different keys: recompute and overwrite
    if stored_sum != _checksum(arrays):
        warnings.warn(f"cache entry {path} fails its checksum; recomputing", stacklevel=3)
        return None
    return arrays


def _write(path: Path, text: str, arrays: dict[str, np.ndarray]) -> None:
    """Write an entry atomically (temporary file, then rename). **Raises:** `OSError`."""
    tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        stamp = {"__key__": np.asarray(text), "__checksum__": np.asarray(_checksum(arrays))}
        np.savez(tmp, **stamp, **arrays)
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise


def read_entry(path, key: dict) -> dict[str, np.ndarray] | None:
    """The arrays of the entry file `path` if it holds exactly `key` (include a code hash in
    `key` yourself) and its checksum matches; None when missing, stale or corrupt (warned)."""
    return _read(Path(path), _canonical(key))


def write_entry(path, key: dict, arrays: dict[str, np.ndarray]) -> None:
    """Write `arrays` under `key` to `path` atomically. **Raises:** `OSError` naming the file."""
    _write(Path(path), _canonical(key), {k: np.asarray(v) for k, v in arrays.items()})


def cached_arrays(
    name: str,
    key: dict,
    compute: Callable[[], dict[str, np.ndarray]],
    *,
    directory: Path | None = None,
    enabled: bool = True,
) -> dict[str, np.ndarray]:
    """Return `compute()`'s arrays, from the cache when a valid entry exists.

    **Arguments:**

    - `name`: a file-name prefix.
    - `key`: every input that determines the result (the code hash is added here).
    - `compute`: returns a dict of arrays.
    - `directory`: default `cache_dir()`.
    - `enabled`: False always recomputes and writes nothing.

    **Returns:** the dict of arrays (NumPy).
    """
    if not enabled:
        return {k: np.asarray(v) for k, v in compute().items()}
    text = _canonical(_full_key(key))
    path = entry_path(name, key, directory)
    arrays = _read(path, text)
    if arrays is not None:
        return arrays
    arrays = {k: np.asarray(v) for k, v in compute().items()}
    try:
        _write(path, text, arrays)
    except OSError as err:
        warnings.warn(f"cache entry {path} not written ({err}); result kept", stacklevel=2)
    return arrays


class CacheInfo(NamedTuple):
    """What the caches hold.

    **Attributes:** `directory` (the array cache folder), `entries` (number of array entries),
    `stale` (entries written by other code than this package's, never served), `bytes` (array
    entries' size), `by_name` (entries per name prefix), `compilation_directory` (None when
    disabled), `compilation_bytes`, `code_hash` (this package's).
    """

    directory: Path
    entries: int
    stale: int
    bytes: int
    by_name: dict[str, int]
    compilation_directory: Path | None
    compilation_bytes: int
    code_hash: str


_ENTRY = re.compile(r"^.+-[0-9a-f]{20}\.npz$")


def _entries(directory: Path) -> list[Path]:
    return sorted(p for p in directory.glob("*.npz") if _ENTRY.match(p.name))


def _is_stale(path: Path) -> bool:
    try:
        with np.load(path, allow_pickle=False) as data:
            return json.loads(str(data["__key__"])).get("code") != code_hash()
    except Exception:
        return True


def _folder_bytes(folder: Path | None) -> int:
    if folder is None or not folder.exists():
        return 0
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def cache_info(directory: Path | None = None) -> CacheInfo:
    """Summarize the array cache in `directory` (default `cache_dir()`) and the compiled code."""
    directory = Path(directory) if directory is not None else cache_dir()
    entries = _entries(directory) if directory.exists() else []
    by_name: dict[str, int] = {}
    for p in entries:
        prefix = p.name.rsplit("-", 1)[0]
        by_name[prefix] = by_name.get(prefix, 0) + 1
    comp = compilation_cache_dir()
    return CacheInfo(
        directory=directory,
        entries=len(entries),
        stale=sum(_is_stale(p) for p in entries),
        bytes=sum(p.stat().st_size for p in entries),
        by_name=by_name,
        compilation_directory=comp,
        compilation_bytes=_folder_bytes(comp),
        code_hash=code_hash(),
    )


def cache_clear(
    directory: Path | None = None, *, stale_only: bool = False, compiled: bool = True
) -> int:
    """Delete array entries (all, or only stale ones) and, unless `stale_only` or not
    `compiled`, the compiled code. **Returns:** the number of array entries removed."""
    directory = Path(directory) if directory is not None else cache_dir()
    removed = 0
    if directory.exists():
        leftovers = list(directory.glob("*-[0-9a-f]*.tmp.npz"))
        for p in _entries(directory) + sorted(leftovers):
            if not stale_only or p.name.endswith(".tmp.npz") or _is_stale(p):
                p.unlink(missing_ok=True)
                removed += not p.name.endswith(".tmp.npz")
    comp = compilation_cache_dir()
    if compiled and not stale_only and comp is not None and comp.exists():
        shutil.rmtree(comp)
    return removed
