"""Product tests of the stability capability: CLI sub-command and reproduce stage (slow)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from jaxflick import cli


def test_cli_help_lists_stability(capsys):
    with pytest.raises(SystemExit):
        cli.main(["stability", "--help"])
    out = capsys.readouterr().out
    assert "k_H*" in out and "--resistance" in out and "--hook" in out


def test_cli_rejects_bad_body(capsys):
    rc = cli.main(["stability", "--body-length", "1.0", "--body-width", "2.0"])
    assert rc == 2
    assert "--body-width" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_stability_closed_form(capsys):
    rc = cli.main(["stability", "--resistance", "closed-form", "--hook", "tangent"])
    assert rc == 0
    out = capsys.readouterr().out
    print(out)
    k = float(next(ln for ln in out.splitlines() if ln.startswith("k_H* =")).split()[2])
    assert 0.25 < k < 2.0
    assert "body_length" in out and "filament_radius" in out


@pytest.mark.slow
def test_stage_quick(tmp_path):
    from jaxflick.reproduce import stability

    res = stability.run(tmp_path, True)
    assert (tmp_path / "fig3.png").exists()
    json.dumps(res)
    ks = res["kh_star"]
    print(f"\nquick stage: k_H* = {ks['ours']:.4f} vs paper {ks['paper']} ({ks['note']})")
    assert 0.25 < ks["ours"] < 2.0
    assert res["neimark_sacker_complex_pair"] is True
    assert res["theta_star_deg"]["ours"] < 0.01
    assert np.isfinite(res["max_precession_deflection_deg"]["ours"])
