"""`jaxflick fit` and `jaxflick synth` on small tables (1D-model loads: fast)."""

import json

import pytest

from jaxflick import cli

TABLE = """# source: hand-written test table (not real data)
run_id,phase,body_length_um,body_width_um,speed_um_per_s
a1,pre-flick,3.1,1.2,90
a2,pre-flick,3.4,1.1,70
b1,post-flick,2.9,1.1,45.5
b2,post-flick,3.0,1.25,80
"""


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
    for name in ("EI_u", "EI_w", "sharpness", "laplace sd", "boot sd", "labels allow"):
        assert name in text
    assert "SYNTHETIC" not in text  # a real table is not labelled synthetic
    fits = json.loads(out.read_text())
    p = fits["euler/two"]["parameters"]
    assert p["EI_u"]["value"] > 0 and p["EI_u"]["laplace_sd"] > 0
    assert fits["euler/two"]["synthetic"] is False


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


@pytest.mark.parametrize("argv", [["synth", "--check"]])
def test_synth_check_passes_for_the_shipped_file(argv, capsys):
    assert cli.main(argv) == 0
    assert "identical" in capsys.readouterr().out
