"""Reproduce stage "runs" in quick mode: figures written, every entry marked synthetic."""

import json

from jaxflick.reproduce import runs as stage


def _comparisons(tree):
    if isinstance(tree, dict):
        if "ours" in tree and "paper" in tree:
            yield tree
            return
        for v in tree.values():
            yield from _comparisons(v)


def test_quick_stage_writes_figures_and_marks_everything_synthetic(tmp_path):
    summary = stage.run(tmp_path, quick=True)
    for name in ("fig1.png", "fig5.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    json.dumps(summary)  # JSON-serialisable
    assert summary["synthetic"] is True and "SYNTHETIC" in summary["source"]
    comps = list(_comparisons(summary))
    assert len(comps) >= 10
    assert all(c.get("synthetic") is True for c in comps)
    for name in ("dynamic_two", "dynamic_single", "euler_two", "euler_single", "euler_two_rft"):
        f = summary["fits"][name]
        assert f["synthetic"] is True and f["converged"] is True
        for p in f["parameters"].values():
            assert p["laplace_sd"] > 0
    print(json.dumps({k: v for k, v in summary.items() if k != "fits"}, indent=1))
