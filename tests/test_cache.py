"""The on-disk caches: keys follow inputs and code, corrupt entries are recomputed with a
warning, a failed write keeps the result, compiled code is reused by a second process."""

import os
import shutil
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

import jaxflick
from jaxflick import _cache, cli
from jaxflick._cache import cache_clear, cache_info, cached_arrays, entry_path, key_hash


def _counter():
    calls = []

    def compute():
        calls.append(1)
        return {"R": np.arange(6.0).reshape(2, 3)}

    return calls, compute


def test_cache_hit_miss_stale_and_corrupt(tmp_path):
    calls, compute = _counter()
    key = {"a": 1.6e-6, "n": 100}
    r1 = cached_arrays("res", key, compute, directory=tmp_path)
    r2 = cached_arrays("res", key, compute, directory=tmp_path)
    assert len(calls) == 1 and np.array_equal(r1["R"], r2["R"])
    # a different parameter is a different entry
    cached_arrays("res", {"a": 1.7e-6, "n": 100}, compute, directory=tmp_path)
    assert len(calls) == 2
    # corrupt the entry: it is detected, reported and recomputed
    path = entry_path("res", key, tmp_path)
    path.write_bytes(b"not an npz")
    with pytest.warns(UserWarning, match="unreadable"):
        r3 = cached_arrays("res", key, compute, directory=tmp_path)
    assert len(calls) == 3 and np.array_equal(r3["R"], r1["R"])
    # truncate it
    path.write_bytes(path.read_bytes()[:100])
    with pytest.warns(UserWarning, match="unreadable"):
        cached_arrays("res", key, compute, directory=tmp_path)
    assert len(calls) == 4
    # tamper with the stored array but keep a valid file: the checksum catches it
    data = dict(np.load(path))
    data["R"] = data["R"] + 1
    np.savez(path, **data)
    with pytest.warns(UserWarning, match="checksum"):
        r4 = cached_arrays("res", key, compute, directory=tmp_path)
    assert len(calls) == 5 and np.array_equal(r4["R"], r1["R"])


def test_key_hash_distinguishes_close_floats():
    assert key_hash({"x": 1.0}) != key_hash({"x": 1.0 + 1e-12})
    assert key_hash({"x": 1.0, "y": 2}) == key_hash({"y": 2, "x": 1.0})


def test_entries_of_other_code_are_never_served(tmp_path, monkeypatch):
    calls, compute = _counter()
    cached_arrays("res", {"a": 1}, compute, directory=tmp_path)
    monkeypatch.setattr(_cache, "code_hash", lambda: "0123456789abcdef")
    cached_arrays("res", {"a": 1}, compute, directory=tmp_path)
    assert len(calls) == 2
    info = cache_info(tmp_path)
    assert info.entries == 2 and info.stale == 1 and info.by_name == {"res": 2}
    assert cache_clear(tmp_path, stale_only=True) == 1
    assert cache_info(tmp_path).entries == 1 and cache_info(tmp_path).stale == 0


_PROBE = textwrap.dedent(
    """
    import numpy as np
    from jaxflick._cache import cached_arrays
    cached_arrays("probe", {"a": 1}, lambda: print("computed") or {"x": np.ones(3)})
    """
)


def test_a_source_change_recomputes_the_entry(tmp_path):
    """A copy of the package: edit one source file and the same inputs are recomputed."""
    pkg = tmp_path / "pkg"
    shutil.copytree(Path(jaxflick.__file__).parent, pkg / "jaxflick")
    env = dict(os.environ, PYTHONPATH=str(pkg), JAXFLICK_CACHE=str(tmp_path / "cache"))
    env["JAXFLICK_COMPILATION_CACHE"] = "off"

    def run():  # run in tmp_path, so the copy (not the working tree) is imported
        out = subprocess.run(
            [sys.executable, "-c", _PROBE],
            env=env,
            cwd=tmp_path,
            capture_output=True,
            text=True,
            check=True,
        )
        return out.stdout.strip()

    assert run() == "computed"
    assert run() == ""  # same code, same inputs: served from the cache
    mesh = pkg / "jaxflick" / "mesh.py"
    mesh.write_text(mesh.read_text() + "\n# a change of the code\n")
    assert run() == "computed"


def test_a_failed_write_keeps_the_result(tmp_path):
    calls, compute = _counter()
    blocked = tmp_path / "file"
    blocked.write_text("")  # a file where the cache folder should be: nothing can be written
    with pytest.warns(UserWarning, match="not written"):
        r = cached_arrays("res", {"a": 1}, compute, directory=blocked / "cache")
    assert len(calls) == 1 and r["R"].shape == (2, 3)


@pytest.mark.validation
def test_second_process_reuses_compiled_code(tmp_path):
    """JAX's persistent compilation cache under the package cache folder: a second process
    loads the compiled function instead of compiling it, and the small program of an eager
    operation too (each compiles in milliseconds, but eager code runs hundreds of them)."""
    script = textwrap.dedent(
        """
        import jax, jax.numpy as jnp
        hits = []
        jax.monitoring.register_event_listener(
            lambda name, **kw: hits.append(name) if name.endswith("cache_hits") else None
        )
        import jaxflick
        f = jax.jit(lambda x: jnp.linalg.solve(x @ x.T + jnp.eye(30), jnp.sin(x)).sum())
        f(jnp.ones((30, 30))).block_until_ready()
        (jnp.arange(5.0) * 2.5).block_until_ready()
        print(len(hits))
        """
    )
    env = dict(os.environ, JAXFLICK_CACHE=str(tmp_path / "cache"))
    env.pop("JAXFLICK_COMPILATION_CACHE", None)
    env.pop("JAX_COMPILATION_CACHE_DIR", None)

    def hits():
        out = subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
        )
        return int(out.stdout.split()[-1])

    assert hits() == 0
    assert (tmp_path / "cache" / "xla").is_dir()
    assert hits() >= 2


def test_cache_command(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("JAXFLICK_CACHE", str(tmp_path))
    monkeypatch.setenv("JAXFLICK_COMPILATION_CACHE", str(tmp_path / "compiled"))
    (tmp_path / "compiled").mkdir()
    (tmp_path / "compiled" / "entry").write_bytes(b"x" * 10)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cached_arrays("res", {"a": 1}, _counter()[1])
    assert cli.main(["cache", "info"]) == 0
    out = capsys.readouterr().out
    assert "1 entries, 0 stale" in out and "res: 1" in out and "compiled" in out
    assert cli.main(["cache", "clear"]) == 0
    assert "removed 1 cache entries" in capsys.readouterr().out
    assert cache_info(tmp_path).entries == 0 and not (tmp_path / "compiled").exists()
