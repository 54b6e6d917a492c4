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
    from jaxflick.reproduce._report import write_report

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
    assert cli.main(argv) == 2
    assert seen["duration"] == pytest.approx(15e-3) and seen["tau"] == pytest.approx(4e-3)
    assert seen["t_wind"] == pytest.approx(2e-3)
    assert seen["motor_torque"] == pytest.approx(1500e-21)
    assert float(seen["body"].length) == pytest.approx(3.0e-6)
    assert float(seen["body"].width) == pytest.approx(1.0e-6)
