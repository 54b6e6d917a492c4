import numpy as np

from jaxflick._cache import cached_arrays, key_hash


def test_cache_hit_miss_stale_and_corrupt(tmp_path):
    calls = []

    def compute():
        calls.append(1)
        return {"R": np.arange(6.0).reshape(2, 3)}

    key = {"a": 1.6e-6, "n": 100}
    r1 = cached_arrays("res", key, compute, directory=tmp_path)
    r2 = cached_arrays("res", key, compute, directory=tmp_path)
    assert len(calls) == 1 and np.array_equal(r1["R"], r2["R"])
    # a different parameter is a different entry
    cached_arrays("res", {"a": 1.7e-6, "n": 100}, compute, directory=tmp_path)
    assert len(calls) == 2
    # corrupt the entry: it is detected and recomputed
    path = tmp_path / f"res-{key_hash(key)}.npz"
    path.write_bytes(b"not an npz")
    r3 = cached_arrays("res", key, compute, directory=tmp_path)
    assert len(calls) == 3 and np.array_equal(r3["R"], r1["R"])
    # tamper with the stored array but keep a valid file: the checksum catches it
    data = dict(np.load(path))
    data["R"] = data["R"] + 1
    np.savez(path, **data)
    r4 = cached_arrays("res", key, compute, directory=tmp_path)
    assert len(calls) == 4 and np.array_equal(r4["R"], r1["R"])


def test_key_hash_distinguishes_close_floats():
    assert key_hash({"x": 1.0}) != key_hash({"x": 1.0 + 1e-12})
    assert key_hash({"x": 1.0, "y": 2}) == key_hash({"y": 2, "x": 1.0})
