"""The reproduce driver: resumable, results kept when a write fails, clear errors, timings
apart from results (fake stages, so these run in seconds)."""

import errno
import json
import sys
import types

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from jaxflick import _io, cli, reproduce  # noqa: E402


def _stage(name, value, calls):
    def run(out, quick):
        calls.append(name)
        fig = plt.figure()
        _io.save_figure(fig, out / f"{name}.png", dpi=20)
        return {"value": {"ours": value, "paper": 1.0}, "timings": {"inner_s": 0.5}}

    mod = types.ModuleType(f"fake_stage_{name}")
    mod.run = run
    return mod


@pytest.fixture
def fake_stages(monkeypatch):
    calls = []
    stages = (("one", "fake_stage_one"), ("two", "fake_stage_two"))
    for (name, module), value in zip(stages, (1.0, 2.0)):
        monkeypatch.setitem(sys.modules, module, _stage(name, value, calls))
    monkeypatch.setattr(reproduce, "STAGES", stages)
    return calls


def test_resume_and_deterministic_summary(tmp_path, fake_stages):
    first = reproduce.reproduce(tmp_path, quick=True)
    text = (tmp_path / "summary.json").read_text()
    assert fake_stages == ["one", "two"]
    assert "wall_time" not in text and "inner_s" not in text  # results only
    timings = json.loads((tmp_path / "timings.json").read_text())
    assert set(timings) == {"one", "two"} and timings["one"]["inner_s"] == 0.5
    again = reproduce.reproduce(tmp_path, quick=True)
    assert fake_stages == ["one", "two"]  # nothing recomputed
    assert again == first and (tmp_path / "summary.json").read_text() == text
    # a stage finished by other code (its marker's code hash differs) is recomputed
    marker = tmp_path / ".stages" / "one.json"
    saved = json.loads(marker.read_text())
    marker.write_text(json.dumps(dict(saved, version="other code")))
    reproduce.reproduce(tmp_path, quick=True)
    assert fake_stages == ["one", "two", "one"]


def test_a_failed_figure_write_keeps_earlier_results(tmp_path, fake_stages, monkeypatch, capsys):
    assert cli.main(["reproduce", "--out", str(tmp_path), "--quick"]) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    real = matplotlib.figure.Figure.savefig

    def full_disk(self, fname, *args, **kwargs):
        if "two" in str(fname):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, fname, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full_disk)
    assert cli.main(["reproduce", "--out", str(tmp_path), "--quick", "--force"]) == 1
    err = capsys.readouterr().err
    assert "two.png" in err and "No space left on device" in err
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    assert after["two.png"] == before["two.png"] and after["summary.json"] == before["summary.json"]
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]


def test_unwritable_out_is_a_clear_error(tmp_path, fake_stages, capsys):
    blocked = tmp_path / "a_file"
    blocked.write_text("")
    assert cli.main(["reproduce", "--out", str(blocked / "results"), "--quick"]) == 1
    err = capsys.readouterr().err
    assert "--out folder" in err and "not writable" in err
    assert fake_stages == []


def test_unknown_stage(tmp_path, fake_stages):
    with pytest.raises(ValueError, match="unknown"):
        reproduce.reproduce(tmp_path, stages=["three"])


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


@pytest.mark.validation
def test_reproduce_quick_end_to_end_is_deterministic_and_resumes(tmp_path, monkeypatch, capsys):
    """`jaxflick reproduce --quick` twice, each from a cold cache: every figure, the same
    summary.json byte for byte; a third call re-uses every finished stage."""
    runs = []
    for i in range(2):
        monkeypatch.setenv("JAXFLICK_CACHE", str(tmp_path / f"cache{i}"))
        out = tmp_path / f"results{i}"
        assert cli.main(["reproduce", "--out", str(out), "--quick"]) == 0
        runs.append((out / "summary.json").read_text())
    assert runs[0] == runs[1]
    for name in FIGURES:
        assert (out / name).stat().st_size > 10_000, name
    assert (out / "movie_flick.gif").stat().st_size > 10_000
    summary = json.loads(runs[0])
    assert summary["quick"] is True
    assert list(summary["stages"]) == [n for n, _ in reproduce.STAGES]
    assert summary["stages"]["stability"]["resolution"] == {
        "body_kwargs": {"n": 200},
        "flagellum_kwargs": {"n_per_ring": 5, "max_spacing_ratio": 1.3},
    }
    report = (out / "report.md").read_text()
    assert "| stability | kh_star |" in report
    assert "*synthetic*" in report  # the runs stage is fed by the synthetic stand-in
    capsys.readouterr()
    assert cli.main(["reproduce", "--out", str(out), "--quick"]) == 0
    captured = capsys.readouterr()
    assert (captured.out + captured.err).count("re-used") == len(reproduce.STAGES)
    assert (out / "summary.json").read_text() == runs[1]
