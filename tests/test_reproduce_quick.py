"""End to end: `jaxflick reproduce --out DIR --quick` writes every figure, summary.json and
report.md, and a second call resumes from the finished stages instead of recomputing them."""

import json
import time

from jaxflick import cli
from jaxflick.reproduce import STAGES

FIGURES = (
    "fig1_mean.png",
    "fig1.png",
    "fig2.png",
    "fig3.png",
    "fig4_flexible_flagellum.png",
    "fig5.png",
    "fig6.png",
    "fig7.png",
    "fig_flick_deflection.png",
    "fig_flick_trajectory.png",
)


def test_reproduce_quick_end_to_end(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("JAXFLICK_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "results"
    assert cli.main(["reproduce", "--out", str(out), "--quick"]) == 0
    for name in FIGURES:
        assert (out / name).stat().st_size > 10_000, name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["quick"] is True
    assert list(summary["stages"]) == [n for n, _ in STAGES]
    report = (out / "report.md").read_text()
    assert "| stability | kh_star |" in report
    assert "*synthetic*" in report  # the runs stage is fed by the synthetic stand-in
    assert (out / "movie_flick.gif").stat().st_size > 10_000
    # resume: every stage is re-used, so the second call is fast and gives the same summary
    t0 = time.perf_counter()
    assert cli.main(["reproduce", "--out", str(out), "--quick"]) == 0
    assert time.perf_counter() - t0 < 30
    again = json.loads((out / "summary.json").read_text())
    assert again["stages"] == summary["stages"]
    captured = capsys.readouterr()
    assert "re-used" in captured.out + captured.err
