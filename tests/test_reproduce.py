"""The reproduce driver: resumable, results kept when a write fails, clear errors, timings
apart from results (fake stages, so these run in seconds).

Also: the hook and runs stages in quick mode (figures written, summary serialisable, synthetic
results kept apart from comparisons with the paper, ranges flagged)."""

import errno
import json
import os
import sys
import types

import matplotlib
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from jaxflick import _io, cli, reproduce  # noqa: E402
from jaxflick.reproduce import flick as flick_stage  # noqa: E402
from jaxflick.reproduce import hook as hook_stage  # noqa: E402
from jaxflick.reproduce import runs as runs_stage  # noqa: E402
from jaxflick.reproduce._report import write_report  # noqa: E402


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
    assert cli.main(["reproduce", "--out", str(tmp_path), "--quick", "--jobs", "1"]) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    real = matplotlib.figure.Figure.savefig

    def full_disk(self, fname, *args, **kwargs):
        if "two" in str(fname):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, fname, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full_disk)
    assert cli.main(["reproduce", "--out", str(tmp_path), "--quick", "--force", "--jobs", "1"]) == 1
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
    with pytest.raises(ValueError, match="jobs"):
        reproduce.reproduce(tmp_path, jobs=0)
    with pytest.raises(SystemExit):
        cli.main(["reproduce", "--out", str(tmp_path), "--jobs", "x"])


STAGE_FILE = """
import os, time

def run(out, quick):
    if {fail}:
        raise RuntimeError("stage {name} failed on purpose")
    time.sleep({sleep})
    (out / "{name}.txt").write_text(str(os.getpid()))
    return {{"value": {value}, "timings": {{"inner_s": 0.1}}}}
"""


def _stage_files(folder, specs):
    stages = []
    for name, value, sleep, fail in specs:
        module = f"jaxflick_test_stage_{name.replace('-', '_')}"
        text = STAGE_FILE.format(name=name, value=value, sleep=sleep, fail=fail)
        (folder / f"{module}.py").write_text(text)
        stages.append((name, module))
    return tuple(stages)


def test_stages_in_worker_processes(tmp_path, monkeypatch):
    """jobs = 2: two stage processes at once (other pids than this one), the same summary as
    in turn; a failing stage raises its error while the others finish and are kept."""
    code = tmp_path / "code"
    code.mkdir()
    monkeypatch.syspath_prepend(str(code))
    specs = [("a", 1.0, 0.5, False), ("b", 2.0, 0.5, False), ("c", 3.0, 0.0, False)]
    monkeypatch.setattr(reproduce, "STAGES", _stage_files(code, specs))
    par = reproduce.reproduce(tmp_path / "par", quick=True, jobs=2)
    seq = reproduce.reproduce(tmp_path / "seq", quick=True, jobs=1)
    assert (
        par["stages"]
        == seq["stages"]
        == {"a": {"value": 1.0}, "b": {"value": 2.0}, "c": {"value": 3.0}}
    )
    assert list(par["stages"]) == ["a", "b", "c"]  # pipeline order, whatever finished first
    pids = {(tmp_path / "par" / f"{n}.txt").read_text() for n in "abc"}
    assert str(os.getpid()) not in pids and len(pids) == 2
    assert (tmp_path / "seq" / "a.txt").read_text() == str(os.getpid())
    assert "TQDM_DISABLE" not in os.environ
    specs = [("d", 1.0, 0.0, True), ("e", 2.0, 0.5, False)]
    monkeypatch.setattr(reproduce, "STAGES", _stage_files(code, specs))
    with pytest.raises(RuntimeError, match="stage d failed on purpose"):
        reproduce.reproduce(tmp_path / "fail", quick=True, jobs=2)
    assert (tmp_path / "fail" / ".stages" / "e.json").exists()
    assert not (tmp_path / "fail" / ".stages" / "d.json").exists()


def test_opt_in_stages_run_only_when_named(tmp_path, monkeypatch):
    """By default a run, quick or full, leaves out the coupled swimmer's flick runs and its
    Floquet onset; naming them runs them."""
    code = tmp_path / "code"
    code.mkdir()
    monkeypatch.syspath_prepend(str(code))
    specs = [(n, 1.0, 0.0, False) for n in ("hook", "flick", "flick-floquet")]
    monkeypatch.setattr(reproduce, "STAGES", _stage_files(code, specs))
    assert list(reproduce.reproduce(tmp_path / "q", quick=True)["stages"]) == ["hook"]
    assert list(reproduce.reproduce(tmp_path / "f", quick=False)["stages"]) == ["hook"]
    named = reproduce.reproduce(tmp_path / "n", quick=True, stages=["flick", "flick-floquet"])
    assert list(named["stages"]) == ["flick", "flick-floquet"]


FIGURES = (
    "fig1_mean.png",
    "fig1.png",
    "fig2.png",
    "fig3.png",
    "fig4_flexible_flagellum.png",
    "fig5.png",
    "fig6.png",
    "fig7.png",
)


@pytest.mark.validation
def test_reproduce_quick_end_to_end_is_deterministic_and_resumes(tmp_path, monkeypatch, capsys):
    """`jaxflick reproduce --quick` twice, each from a cold array cache (every result
    recomputed): every figure, the same summary.json byte for byte; a third call re-uses
    every finished stage. The two share one empty persistent compilation cache, so the
    second runs the first's compiled code loaded from disk: that must not change a number
    either."""
    runs = []
    monkeypatch.setenv("JAXFLICK_COMPILATION_CACHE", str(tmp_path / "xla"))
    for i in range(2):
        monkeypatch.setenv("JAXFLICK_CACHE", str(tmp_path / f"cache{i}"))
        out = tmp_path / f"results{i}"
        assert cli.main(["reproduce", "--out", str(out), "--quick"]) == 0
        runs.append((out / "summary.json").read_text())
    assert runs[0] == runs[1]
    for name in FIGURES:
        assert (out / name).stat().st_size > 10_000, name
    summary = json.loads(runs[0])
    assert summary["quick"] is True
    quick_stages = [n for n, _ in reproduce.STAGES if n not in reproduce.OPT_IN]
    assert list(summary["stages"]) == quick_stages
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
    assert (captured.out + captured.err).count("re-used") == len(quick_stages)
    assert (out / "summary.json").read_text() == runs[1]


@pytest.mark.validation
def test_flick_stage_quick(tmp_path):
    """The opt-in flick stage in quick mode (a 0.3 ms stiff-hook window): its figures, movie
    and a JSON-serialisable summary of a run that neither flicked nor left the model."""
    summary = flick_stage.run(tmp_path, quick=True)
    for name in summary["figures"]:
        assert (tmp_path / name).stat().st_size > 10_000, name
    assert (tmp_path / "movie_flick.gif").stat().st_size > 10_000
    json.dumps(summary)
    run = summary["runs"]["k_h_1"]
    assert run["simulated_ms"] == pytest.approx(0.3)
    assert not run["flick"] and run["stopped_invalid_ms"] is None


@pytest.mark.validation
def test_hook_stage_quick(tmp_path):
    """Writes fig2/6/7 PNGs; every paper comparison entry has ours/paper/note."""
    summary = hook_stage.run(tmp_path, quick=True)
    for name in ("fig2.png", "fig6.png", "fig7.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    json.dumps(summary)
    cmp = [v for v in summary.values() if isinstance(v, dict)]
    assert len(cmp) >= 10 and all({"ours", "paper", "note"} <= set(v) for v in cmp)
    # Our own values (quick grids): beta_phi reproduces 0.5/k_H; linear fits within 5%.
    assert summary["beta_phi_max_abs_diff_vs_EqA1"]["ours"] < 1e-8
    assert summary["linear_fit_max_error_theta_pct"]["ours"] < 5.0
    assert summary["linear_fit_max_error_phi_pct"]["ours"] < 5.0
    assert abs(summary["force_effect_direction_pct_k_ge_0.4"]["ours"] - 4.0) < 0.02
    print(json.dumps({k: v for k, v in summary.items() if isinstance(v, dict)}, indent=1))


@pytest.mark.validation
def test_quick_stage_writes_figures_and_keeps_synthetic_results_apart(tmp_path):
    summary = runs_stage.run(tmp_path, quick=True)
    for name in ("fig1.png", "fig5.png", "fig_fit_recovery.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    json.dumps(summary)  # JSON-serialisable
    cell = summary["table_one_cell"]
    assert cell["dynamic_speed_um_s"] < cell["euler_speed_um_s"]
    assert cell["dynamic_over_euler_torque"]["ours"] < 1
    demo = summary["demonstration"]
    assert demo["synthetic"] is True and demo["truth"]["criterion"] == "dynamic"
    for name in ("EI_u_vs_truth", "EI_w_vs_truth"):
        assert "paper" not in demo[name] and "truth" in demo[name]
    for crit in ("dynamic", "euler"):
        r = demo["recovery"][crit]
        assert 0 <= r["coverage_95"]["ours"] <= 1 and r["coverage_95"]["nominal"] == 0.95
    text = write_report({"stages": {"runs": summary}}, tmp_path / "report.md")
    main, _, demo_text = text.partition("## Pipeline demonstration")
    assert "dynamic_over_euler_torque" in main and "EI_u_vs_truth" not in main
    assert "EI_u_vs_truth" in demo_text and "coverage_95" in demo_text
    print(json.dumps({k: v for k, v in summary.items() if k != "demonstration"}, indent=1))
    print(demo["criteria"], {k: demo[k]["ours"] for k in ("EI_u_vs_truth", "EI_w_vs_truth")})


def test_report_flags_ranges_and_separates_synthetic_rows(tmp_path):
    summary = {
        "stages": {
            "s": {
                "inside": {"ours": 1.2, "paper": [0.4, 1.7]},
                "above": {"ours": 1.718, "paper": [0.4, 1.7]},
                "ineq": {"ours": 0.3, "paper": "< 1"},
                "fit": {"ours": "< 3e-26", "truth": 3e-26},
                "cov": {"ours": 0.7, "nominal": 0.68},
            }
        }
    }
    text = write_report(summary, tmp_path / "r.md")
    main, _, demo = text.partition("## Pipeline demonstration")
    assert "| s | inside | 1.2 | [0.4, 1.7] | inside |" in main
    assert "**OUTSIDE** (+1.1% above the range)" in main
    assert "| s | ineq | 0.3 | < 1 | satisfied |" in main
    assert "fit" not in main.split("| --- |")[-1] and "| s | fit | < 3e-26 | truth 3e-26 |" in demo
    assert "+2.0 points" in demo


def test_stage_critical_is_computed_once_and_read_back_whole(tmp_path, monkeypatch):
    """The stage swimmer's k_H* (shared by the stability and flexible stages) is computed
    once per mode and code; the second call reads every field back from the disk cache."""
    import jax.numpy as jnp
    import numpy as np

    from jaxflick import stability
    from jaxflick.reproduce import stability as stability_stage

    monkeypatch.setenv("JAXFLICK_CACHE", str(tmp_path))
    calls = []
    pair = jnp.array([0.9 + 0.1j, 0.9 - 0.1j])
    made = stability.CriticalResult(
        jnp.asarray(0.55),
        jnp.asarray(3),
        jnp.array([0.5, 0.6]),
        pair,
        0.9 * pair,
        1.1 * pair,
        jnp.asarray(True),
        0,
    )

    def fake_critical(sw):
        calls.append(sw)
        return made

    monkeypatch.setattr(stability_stage, "build_swimmer", lambda quick: (f"swimmer {quick}", ""))
    monkeypatch.setattr(stability, "critical_kh", fake_critical)
    first = stability_stage.stage_critical(True)
    second = stability_stage.stage_critical(True)
    assert calls == ["swimmer True"]
    for a, b in ((first, made), (second, made)):
        for f in stability_stage._CRITICAL_FIELDS:
            assert np.array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f))), f
    stability_stage.stage_critical(False)  # the other mode is its own entry
    assert calls == ["swimmer True", "swimmer False"]


def test_flick_floquet_stage_searches_two_resolutions_in_full_mode(tmp_path, monkeypatch):
    """The flick-floquet stage's driving (the searches themselves are `flick.critical_kh`'s
    and `critical_kh_secant`'s tests; stand-ins here): full mode searches the default
    resolution with side analyses, then the fine one by the secant iteration from the first
    k_H** with the slope of its side analyses, and reports the change; quick mode one search
    and no change."""
    import numpy as np

    from jaxflick import flick, stability
    from jaxflick.reproduce import flick_floquet as stage
    from jaxflick.reproduce import stability as stability_stage

    truth = {(20, 30, 200): 0.676, (40, 40, 400): 0.671, (6, 6, 60): 0.384}
    searches = []

    def fake_secant(model, k_start, slope, **kw):
        searches.append((model, dict(kw, k_start=k_start, slope=slope)))
        return types.SimpleNamespace(k_h=truth[model], analyses=2, bracketed=True)

    def fake_critical(model, **kw):
        searches.append((model, kw))
        k = truth[model]
        lead = 0.99 * np.exp(0.148j)
        z = np.array([lead, np.conj(lead), 0.3])
        return types.SimpleNamespace(
            k_h=k,
            multipliers=z / abs(lead),
            multipliers_below=1.005 * z,
            multipliers_above=0.995 * z,
            k_values=np.array([0.9 * k, k, 1.1 * k]),
            spectral_radii=np.array([1.01, 1.0, 0.99]),
            analysis=None,
            complex_pair=True,
            frequency=27.4,
            period=8.6e-4,
            analyses=3,
            jvps=50,
        )

    s = np.linspace(0.0, 1.0, 8)
    x = np.stack([s, 0.1 * s**2, 0.0 * s], 1) * 1e-6
    monkeypatch.setattr(
        flick, "flick_swimmer", lambda n_hook, n_flagellum, n_body: (n_hook, n_flagellum, n_body)
    )
    monkeypatch.setattr(flick, "critical_kh", fake_critical)
    monkeypatch.setattr(flick, "critical_kh_secant", fake_secant)
    monkeypatch.setattr(flick, "rigid_flagellum_swimmer", lambda m: m)
    monkeypatch.setattr(flick, "mode_shape", lambda m, a: (x, 1e-8 * (1 + 1j) * x))
    monkeypatch.setattr(stability_stage, "build_swimmer", lambda quick: ("rigid", None))
    monkeypatch.setattr(
        stability, "critical_kh", lambda sw: types.SimpleNamespace(k_h=0.55 if sw else 0.0)
    )
    for d in ("full", "quick"):
        (tmp_path / d).mkdir()
    full = stage.run(tmp_path / "full", quick=False)
    assert [m for m, _ in searches] == [(20, 30, 200), (40, 40, 400)]
    assert searches[0][1]["probe"] == stage.PROBE
    fine_kw = searches[1][1]
    assert fine_kw["k_start"] == 0.676 and fine_kw["tol"] == stage.FINER_NEWTON_TOL
    # the side analyses' |multiplier| 1.005 x 0.99 / 0.995 x 0.99 at 0.676 (1 -+ PROBE)
    assert fine_kw["slope"] == pytest.approx(0.99 * 0.01 / (2 * stage.PROBE * 0.676))
    change = full["coupled_kh_star_resolution_change"]
    assert change["change"] == pytest.approx(0.671 / 0.676 - 1)
    assert change["finer_resolution"] == dict(n_hook=40, n_flagellum=40, n_body=400)
    assert change["finer_bracketed"] and change["finer_analyses"] == 2
    assert full["coupled_kh_star"]["ours"] == 0.676 and full["resolution"]["n_body"] == 200
    assert (tmp_path / "full" / "fig_flick_floquet.png").stat().st_size > 10_000
    json.dumps(full)  # serialisable
    searches.clear()
    quick = stage.run(tmp_path / "quick", quick=True)
    assert [m for m, _ in searches] == [(6, 6, 60)]
    assert quick["coupled_kh_star_resolution_change"] is None
