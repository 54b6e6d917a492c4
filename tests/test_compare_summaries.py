"""benchmarks/compare_summaries.py: every differing number or string is reported."""

import importlib.util
import json
from pathlib import Path

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "compare_summaries.py"
_spec = importlib.util.spec_from_file_location("compare_summaries", _PATH)
cs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cs)


def test_reports_numbers_strings_keys_and_skips_timings(tmp_path):
    a = {"x": 1.0, "l": [1, 2, "s"], "wall_s": 3.0, "d": {"n": None, "b": True}, "h": "a"}
    b = {"x": 1.0 + 1e-14, "l": [1, 2.5, "t"], "wall_s": 9.0, "d": {"n": None, "b": False, "e": 1}}
    b["h"] = "b"
    diffs = cs.compare(a, b, 1e-12, 0.0, ignore=("h",))
    assert sorted(diffs) == sorted(
        [
            "$.l[1]: 2 != 2.5 (relative difference 2.000e-01)",
            "$.l[2]: 's' != 't'",
            "$.d.b: True != False",
            "$.d.e: only in B",
        ]
    )
    pa, pb = tmp_path / "a.json", tmp_path / "b.json"
    pa.write_text(json.dumps(a))
    pb.write_text(json.dumps(b))
    assert cs.main([str(pa), str(pb)]) == 1
    assert cs.main([str(pa), str(pa)]) == 0
