"""The command line: sub-commands, lab units, `jaxflick fit` and `jaxflick synth` end to end."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from jaxflick import cli
from jaxflick.reproduce import STAGES, reproduce

ROOT = Path(__file__).resolve().parents[1]


def test_version_and_help(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0
    assert "jaxflick" in capsys.readouterr().out
    parser = cli.build_parser()
    help_text = parser.format_help()
    assert "reproduce" in help_text
    sub = parser._subparsers._group_actions[0].choices
    for name, p in sub.items():
        assert p.description or p.format_help(), name


def test_unknown_stage_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="unknown; valid stages are"):
        reproduce(tmp_path, quick=True, stages=["no-such-stage"])


def test_readme_quick_start_is_two_commands_and_ci_runs_the_test_one():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"<!-- (\w+)-command -->\n```bash\n(.*?)\n```", text)
    names = [b[0] for b in blocks]
    assert names == ["reproduce", "test"]
    assert "jaxflick reproduce" in blocks[0][1]
    assert "pytest" in blocks[1][1]
    ci = (ROOT / ".ci" / "run").read_text()
    assert "test-command" in ci  # CI extracts and runs exactly the README's test command


def test_module_entry_point_runs():
    out = subprocess.run(
        [sys.executable, "-m", "jaxflick.cli", "--help"], capture_output=True, text=True, check=True
    )
    assert "reproduce" in out.stdout


def test_stages_are_registered_in_dependency_order():
    names = [n for n, _ in STAGES]
    assert len(names) == len(set(names))
    order = ["hook", "hydrodynamics", "stability", "flexible", "runs"]
    present = [n for n in order if n in names]
    assert [n for n in names if n in order] == present


def test_summary_written(tmp_path):
    summary = reproduce(tmp_path, quick=True, stages=[])
    assert json.loads((tmp_path / "summary.json").read_text()) == summary


def test_report_tabulates_comparisons(tmp_path):
    from jaxflick.reproduce import write_report

    summary = {
        "jaxflick_version": "x",
        "quick": True,
        "stages": {
            "s": {
                "kh_star": {"ours": 0.5, "paper": 0.552, "note": "n"},
                "fit": {"EI": {"ours": 1.0, "paper": 2.0, "synthetic": True}},
                "other": 3,
            }
        },
    }
    text = write_report(summary, tmp_path / "report.md")
    assert "| s | kh_star | 0.5 | 0.552 | -9.4% | n |" in text
    assert "*synthetic*" in text and "fit.EI" in text


def test_summary_keeps_stages_finished_earlier(tmp_path):
    from jaxflick._cache import code_hash

    marker = tmp_path / ".stages" / "hook.json"
    marker.parent.mkdir(parents=True)
    marker.write_text(json.dumps({"quick": True, "version": code_hash(), "result": {"x": 1}}))
    summary = reproduce(tmp_path, quick=True, stages=[])
    assert summary["stages"] == {"hook": {"x": 1}}
    # a marker from the other mode is not mixed in
    assert reproduce(tmp_path, quick=False, stages=[])["stages"] == {}


def test_flick_command_takes_lab_units(monkeypatch):
    """`jaxflick flick` lengths in um, times in ms, torque in pN nm; the API gets SI."""
    import jaxflick.flick

    seen = {}

    def fake_run_flick(k_h, **kw):
        seen.update(kw, k_h=k_h)
        raise ValueError("stop after the arguments")

    monkeypatch.setattr(jaxflick.flick, "run_flick", fake_run_flick)
    argv = ["flick", "--k-h", "0.3", "--duration", "15", "--tau", "4", "--t-wind", "2"]
    argv += ["--motor-torque", "1500", "--body-length", "3.0", "--body-width", "1.0"]
    argv += ["--rtol", "1e-4"]
    assert cli.main(argv) == 2
    assert seen["rtol"] == pytest.approx(1e-4)
    assert seen["duration"] == pytest.approx(15e-3) and seen["tau"] == pytest.approx(4e-3)
    assert seen["t_wind"] == pytest.approx(2e-3)
    assert float(seen["motor"].torque) == pytest.approx(1500e-21)
    assert seen["motor"].knee_hz == pytest.approx(1700.0)
    assert float(seen["body"].length) == pytest.approx(3.0e-6)
    assert float(seen["body"].width) == pytest.approx(1.0e-6)


TABLE = """# source: hand-written test table (not real data)
run_id,phase,body_length_um,body_width_um,speed_um_per_s
a1,pre-flick,3.1,1.2,90
a2,pre-flick,3.4,1.1,70
b1,post-flick,2.9,1.1,45.5
b2,post-flick,3.0,1.25,80
"""


@pytest.mark.validation
def test_fit_command_prints_a_table_and_writes_json(tmp_path, capsys):
    path = tmp_path / "runs.csv"
    path.write_text(TABLE)
    out = tmp_path / "fits.json"
    rc = cli.main(
        [
            "fit",
            str(path),
            "--loads",
            "rft",
            "--criterion",
            "euler",
            "--stiffness",
            "two",
            "--bootstrap",
            "0",
            "--json",
            str(out),
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "euler criterion, two stiffness" in text
    for name in ("EI_u", "EI_w", "sharpness", "profile likelihood", "labels allow"):
        assert name in text
    # the labels (pre-flick flicked, post-flick not) bound EI_u from above, EI_w from below
    assert "upper bound only" in text and "lower bound only" in text
    assert "SYNTHETIC" not in text  # a real table is not labelled synthetic
    fits = json.loads(out.read_text())
    p = fits["euler/two"]["parameters"]
    assert p["EI_u"]["kind"] == "upper bound" and p["EI_u"]["estimate"] is None
    assert p["EI_u"]["interval_95"][1] > 0
    assert fits["euler/two"]["synthetic"] is False


def _flick_table(tmp_path):
    rows = [TABLE.splitlines()[1] + ",flick"]
    speeds = [20, 30, 40, 50, 60, 70, 80, 90]
    for i, u in enumerate(speeds):
        for phase in ("pre-flick", "post-flick"):
            flick = "yes" if u > (45 if phase == "pre-flick" else 75) else "no"
            rows.append(f"{phase[:3]}{i},{phase},3.2,1.2,{u + i % 3},{flick}")
    path = tmp_path / "runs.csv"
    path.write_text("\n".join(rows) + "\n")
    return path


@pytest.mark.validation
def test_fit_command_with_a_flick_column(tmp_path, capsys):
    """End to end on a table in the schema with a flick column: flicks in both phases, so
    both stiffnesses come out as values with intervals (Euler criterion: no k_H* needed)."""
    path = _flick_table(tmp_path)
    rc = cli.main(
        [
            "fit",
            str(path),
            "--loads",
            "rft",
            "--criterion",
            "euler",
            "--stiffness",
            "two",
            "--json",
            str(tmp_path / "f.json"),
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "16 runs (8 pre-flick, 7 ending in a flick)" in text
    fits = json.loads((tmp_path / "f.json").read_text())
    for name in ("EI_u", "EI_w"):
        p = fits["euler/two"]["parameters"][name]
        assert p["kind"] == "value"
        assert p["interval_95"][0] < p["estimate"] < p["interval_95"][1]


@pytest.mark.slow
def test_fit_command_with_both_criteria_prints_the_likelihood_ratio(tmp_path, capsys):
    path = _flick_table(tmp_path)
    rc = cli.main(
        [
            "fit",
            str(path),
            "--loads",
            "rft",
            "--stiffness",
            "two",
            "--json",
            str(tmp_path / "f.json"),
        ]
    )
    assert rc == 0
    assert "log likelihood ratio dynamic/Euler" in capsys.readouterr().out
    assert "dynamic_vs_euler/two" in json.loads((tmp_path / "f.json").read_text())


def test_fit_command_errors_name_the_file_row_and_column(tmp_path, capsys):
    path = tmp_path / "bad.csv"
    path.write_text(TABLE.replace("b1,post-flick", "b1,mid-flick"))
    assert cli.main(["fit", str(path), "--loads", "rft"]) == 2
    err = capsys.readouterr().err
    assert "bad.csv, row 3 (line 5), column 'phase': unknown phase 'mid-flick'" in err


def test_fit_command_needs_exactly_one_table(capsys):
    assert cli.main(["fit"]) == 2
    assert "exactly one" in capsys.readouterr().err


def test_help_texts_are_complete():
    parser = cli.build_parser()
    sub = parser._subparsers._group_actions[0].choices
    for name in ("fit", "synth"):
        assert sub[name].description
        for action in sub[name]._actions:
            if action.dest not in ("help",):
                assert action.help, (name, action.dest)


def test_synth_writes_a_table_with_its_truth(tmp_path, capsys):
    out = tmp_path / "s.csv"
    argv = [
        "synth",
        "--ei-u",
        "8e-27",
        "--ei-w",
        "2e-26",
        "--criterion",
        "euler",
        "--noise",
        "0.1",
        "--n-runs",
        "12",
        "--seed",
        "4",
        "--out",
        str(out),
    ]
    assert cli.main(argv) == 0
    assert "12 SYNTHETIC runs" in capsys.readouterr().out
    text = out.read_text()
    assert "# truth.criterion: euler" in text and "# truth.EI_w: 2e-26" in text
    assert "# generator.noise: 0.1" in text and "# synthetic: true" in text
