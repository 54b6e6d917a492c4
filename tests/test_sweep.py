"""jaxflick.sweep: points, validation, sharding identity over 1/2/4 devices, resuming,
failure rows, CSV/JSON/figure output and the `jaxflick sweep` command."""

import csv
import json
import os
import subprocess
import sys
import types
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from jaxflick import cli, hook, plots, rft
from jaxflick import sweep as sw
from jaxflick._cache import code_hash
from jaxflick.params import CellBody, Flagellum, Fluid

ROOT = Path(__file__).resolve().parents[1]
N_STEPS = 64  # cheap hook integrations: the tests compare the sweep with the same solve
CHUNK = 3  # one chunk size (one compiled program) for the in-process end-angle sweeps


def _read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_grid_order_and_table_checks():
    pts = sw.grid(k_h=[0.5, 1.0, 2.0], m=[0.0, 0.3])
    assert pts.shape == (3, 2) and pts.n == 6
    np.testing.assert_array_equal(pts.columns["k_h"], [0.5, 0.5, 1.0, 1.0, 2.0, 2.0])
    np.testing.assert_array_equal(pts.columns["m"], [0.0, 0.3] * 3)
    assert sw.table({"k_h": [1.0, 2.0], "m": [0.1, 0.2]}).shape is None
    with pytest.raises(ValueError, match="different lengths"):
        sw.table({"k_h": [1.0, 2.0], "m": [0.1]})
    with pytest.raises(ValueError, match="1-D"):
        sw.grid(k_h=[[1.0]])


def test_invalid_points_rejected_before_computing(tmp_path):
    geo = sw.grid(body_length=[3e-6, 2e-6], body_width=[1e-6, 2.5e-6])
    # point 1 = (3 um, 2.5 um) is fine; point 3 = (2 um, 2.5 um) has width > length
    with pytest.raises(ValueError, match=r"point 3 \(body_length = 2e-06.*body_width.*exceeds"):
        sw.sweep("kh_star", geo, out_dir=tmp_path, progress=False)
    bad = sw.table({"body_length": [3e-6, 3e-6], "body_width": [1e-6, -1e-6]})
    with pytest.raises(ValueError, match=r"point 1 .*body_width = -1e-06 m must be finite"):
        sw.sweep("kh_star", bad, out_dir=tmp_path, progress=False)
    with pytest.raises(ValueError, match="not parameters of quantity 'kh_star'"):
        sw.sweep("kh_star", {"speed": [1e-5]}, progress=False)
    with pytest.raises(ValueError, match="needs the parameters \\['speed'\\]"):
        sw.sweep("hook_loads", {"body_length": [3e-6]}, progress=False)
    with pytest.raises(ValueError, match="either k_h or"):
        sw.sweep("end_angles", {"k_h": [1.0], "hook_ei": [1e-25], "m": [0.1]}, progress=False)
    with pytest.raises(ValueError, match="options \\['n_step'\\]"):
        sw.sweep("end_angles", {"m": [0.1]}, options={"n_step": 3}, progress=False)
    with pytest.raises(ValueError, match="body_model"):
        sw.sweep("kh_star", geo, options={"body_model": "sphere"}, progress=False)
    with pytest.raises(ValueError, match="quantity = 'onset'"):
        sw.sweep("onset", geo, progress=False)
    with pytest.raises(ValueError, match="chunk_size"):
        sw.sweep("end_angles", {"m": [0.1]}, chunk_size=0, progress=False)
    with pytest.raises(ValueError, match=r"devices = 0 devices is invalid.*per process: \[0\]"):
        sw.sweep("end_angles", {"m": [0.1]}, devices=[], progress=False)
    # EI given: k_h = EI/(|M_M| L_H) is checked too (here 5000 > 100)
    with pytest.raises(ValueError, match="point 0 .*k_h = EI"):
        sw.sweep("end_angles", {"hook_ei": [1e-15], "m": [0.1]}, progress=False)
    assert not (tmp_path / "chunks").exists()  # nothing was computed or written


def test_end_angles_sweep_matches_hook_and_writes_files(tmp_path):
    pts = sw.grid(hook_ei=[2e-26, 3.6e-26, 1e-25], m=[0.0, 0.2, 0.45])
    res = sw.sweep(
        "end_angles",
        pts,
        options={"n_steps": N_STEPS},
        out_dir=tmp_path,
        chunk_size=CHUNK,
        progress=False,
    )
    k = pts.columns["hook_ei"] / (2000e-21 * 100e-9)  # Table I hook length and motor torque
    theta, phi = hook.end_angles(k, pts.columns["m"], motor_sign=-1.0, n_steps=N_STEPS)
    np.testing.assert_allclose(res.parameters["k_h"], k, rtol=1e-15)
    np.testing.assert_allclose(res.values["theta"], theta, rtol=0, atol=1e-13)
    np.testing.assert_allclose(res.values["phi"], phi, rtol=0, atol=1e-13)
    assert res.ok.all() and res.computed_chunks == (0, 1, 2)
    rows = _read_csv(tmp_path / "results.csv")
    assert len(rows) == 9 and rows[4]["status"] == "ok" and rows[4]["reason"] == ""
    assert float(rows[4]["theta_rad"]) == res.values["theta"][4]  # exact round trip
    assert float(rows[4]["hook_ei_N_m2"]) == 3.6e-26
    settings = json.loads((tmp_path / "settings.json").read_text())
    assert settings["quantity"] == "end_angles" and settings["n_points"] == 9
    assert settings["options"] == {"n_steps": N_STEPS, "solver": "rk4"}
    assert settings["source_hash"] == code_hash()
    fig = plots.fig_sweep(res.figure_data(units="lab"))
    assert len(fig.axes) == 2  # the map and its colour bar
    one = sw.sweep(
        "end_angles", sw.grid(m=[0.1, 0.2]), options={"n_steps": N_STEPS}, chunk_size=CHUNK
    )
    assert len(plots.fig_sweep(one.figure_data("phi")).axes) == 1


def test_resume_after_interruption(tmp_path):
    pts = sw.grid(k_h=np.linspace(0.4, 2.0, 5), m=[0.1, 0.3])  # 10 points, chunks of 3: 4
    kw = dict(options={"n_steps": N_STEPS}, out_dir=tmp_path, chunk_size=CHUNK, progress=False)
    seen = []

    def stop_after_two(i, arrays):
        seen.append(i)
        if i == 1:
            raise KeyboardInterrupt  # as a user's Ctrl-C after the second chunk

    with pytest.raises(KeyboardInterrupt):
        sw.sweep("end_angles", pts, on_chunk=stop_after_two, **kw)
    assert seen == [0, 1] and len(list((tmp_path / "chunks").glob("*.npz"))) == 2
    assert not (tmp_path / "results.csv").exists()
    again = []
    res = sw.sweep("end_angles", pts, on_chunk=lambda i, a: again.append(i), **kw)
    assert again == [2, 3] and res.computed_chunks == (2, 3) and res.loaded_chunks == (0, 1)
    full = sw.sweep("end_angles", pts, options={"n_steps": N_STEPS}, chunk_size=CHUNK)
    np.testing.assert_array_equal(res.values["theta"], full.values["theta"])
    np.testing.assert_array_equal(res.values["phi"], full.values["phi"])
    # a corrupt chunk file is recomputed, not trusted
    path = next((tmp_path / "chunks").glob("end_angles-00002-*.npz"))
    path.write_bytes(b"garbage")
    assert sw.sweep("end_angles", pts, **kw).computed_chunks == (2,)
    # other points: other chunk keys, everything recomputed (as for other options or code)
    moved = sw.grid(k_h=np.linspace(0.4, 2.0, 5), m=[0.1, 0.35])
    other = sw.sweep("end_angles", moved, **kw)
    assert other.computed_chunks == (0, 1, 2, 3) and other.loaded_chunks == ()


_IDENTITY_SCRIPT = """
import json, sys
import numpy as np, jax
from jaxflick import sweep as sw
pts = sw.grid(k_h=np.linspace(0.3, 2.0, 5), m=[0.0, 0.15, 0.4])
res = sw.sweep("end_angles", pts, options={"n_steps": 64}, out_dir=sys.argv[1], chunk_size=5,
               progress=False)
print(json.dumps({"devices": len(jax.devices())}))
"""


def _run_on_devices(n, out):
    env = dict(os.environ)
    env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={n}"
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    r = subprocess.run(
        [sys.executable, "-c", _IDENTITY_SCRIPT, str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["devices"] == n
    rows = _read_csv(out / "results.csv")
    return np.array([[float(r["theta_rad"]), float(r["phi_rad"])] for r in rows])


@pytest.mark.validation
def test_results_identical_on_1_2_4_devices(tmp_path):
    """15 points in chunks of 5 (padded to 8 on 4 devices): per-point results must not
    depend on how the points are split over devices."""
    ref = _run_on_devices(1, tmp_path / "d1")
    for n in (2, 4):
        out = tmp_path / f"d{n}"
        got = _run_on_devices(n, out)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
        assert json.loads((out / "settings.json").read_text())["devices"] == n
    assert np.isfinite(ref).all() and ref.shape == (15, 2)


def _arccos_quantity():
    """A test quantity with a known failure: theta = arccos(1 - m) has no value for m > 2."""

    def compute(inp, options):
        del options
        x = 1.0 - inp["m"]
        ok = jnp.abs(x) <= 1.0
        return {"theta": jnp.arccos(jnp.where(ok, x, 0.0))}, jnp.where(ok, 0, 1)

    return sw.Quantity(
        name="test_arccos",
        description="theta = arccos(1 - m) (test)",
        parameters=("m",),
        required=("m",),
        outputs=("theta",),
        prepare=lambda rows, options: {"m": rows["m"]},
        compute=compute,
        reasons=("ok", "1 - m outside [-1, 1]"),
        main="theta",
    )


def test_failed_points_reported_others_kept(tmp_path):
    q = _arccos_quantity()
    pts = sw.grid(m=[0.0, 0.5, 2.5, 1.0, 3.0])
    res = sw.sweep(q, pts, out_dir=tmp_path, chunk_size=2, progress=False)
    np.testing.assert_array_equal(res.result, [0, 0, 1, 0, 1])
    np.testing.assert_allclose(res.values["theta"][[0, 1, 3]], np.arccos([1.0, 0.5, 0.0]))
    assert np.isnan(res.values["theta"][[2, 4]]).all()
    rows = _read_csv(tmp_path / "results.csv")
    assert [r["status"] for r in rows] == ["ok", "ok", "failed", "ok", "failed"]
    assert rows[2]["reason"] == "1 - m outside [-1, 1]" and rows[2]["theta_rad"] == "nan"
    assert json.loads((tmp_path / "settings.json").read_text())["failed_points"] == 2
    with pytest.raises(ValueError, match="unknown names"):
        sw.register(sw.Quantity("x", "", ("not_a_parameter",), ("theta",), None, None))


def test_hook_loads_rft_matches_direct():
    pts = sw.table({"body_length": [2.4e-6, 3.2e-6, 4e-6], "speed": [50e-6, 70e-6, 90e-6]})
    res = sw.sweep("hook_loads", pts, options={"model": "rft"}, progress=False)
    for i in range(3):
        body = CellBody(length=pts.columns["body_length"][i], width=1.2e-6)
        ref = rft.loads_at_speed(body, Flagellum(), Fluid(), pts.columns["speed"][i])
        np.testing.assert_allclose(res.values["F_x"][i], ref.F_x, rtol=1e-13)
        np.testing.assert_allclose(res.values["M_x"][i], ref.M_x, rtol=1e-13)
        np.testing.assert_allclose(res.values["rotation_rate"][i], ref.omega, rtol=1e-13)


def test_read_table_units(tmp_path):
    path = tmp_path / "cells.csv"
    path.write_text(
        "# two cells\nid,body_length_um,body_width_m,speed_um_per_s\n"
        "a,3.0,1.1e-6,60\nb,2.5,1.0e-6,80\n"
    )
    pts = sw.read_table(path)
    np.testing.assert_allclose(pts.columns["body_length"], [3e-6, 2.5e-6])
    np.testing.assert_allclose(pts.columns["speed"], [60e-6, 80e-6])
    path.write_text("body_length_furlong\n1\n")
    with pytest.raises(ValueError, match="unknown column 'body_length_furlong'"):
        sw.read_table(path)


def test_cli_sweep(tmp_path, capsys):
    out = tmp_path / "run"
    argv = [
        "sweep",
        "end_angles",
        "--grid",
        "k_h=0.5:1.5:3",
        "--grid",
        "m=0,0.3",
        "--set",
        f"n_steps={N_STEPS}",
        "--chunk-size",
        str(CHUNK),
        "--out",
        str(out),
        "--no-progress",
    ]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "6 points, 2 chunks computed, 0 read back, 0 failed" in text
    rows = _read_csv(out / "results.csv")
    assert set(rows[0]) >= {"k_h", "m", "theta_deg", "phi_deg", "motor_torque_pN_nm"}
    assert float(rows[0]["motor_torque_pN_nm"]) == 2000.0
    assert (out / "sweep.png").stat().st_size > 0
    assert cli.main(argv) == 0 and "0 chunks computed, 2 read back" in capsys.readouterr().out
    bad = ["sweep", "kh_star", "--grid", "body_width=-1", "--out", str(tmp_path / "b")]
    assert cli.main(bad) == 2
    assert "point 0" in capsys.readouterr().err
    assert cli.main(["sweep", "coupled_kh_star", "--list-options"]) == 0  # no --out needed
    assert 'resolution = "small"' in capsys.readouterr().out
    assert cli.main(["sweep", "end_angles", "--grid", "m=0.1"]) == 2
    assert "--out is required" in capsys.readouterr().err


def test_rft_flagellum_matrices_are_the_swimmers():
    """The kh_star quantity's 1D flagellum matrices (one vmapped call over the points) equal
    `rft.centreline_resistance` with spin drag, as `swim.Swimmer.from_params` builds them."""
    from jaxflick import rft
    from jaxflick.sweep._quantities import _flagellum_matrices

    rows = {
        "pitch": np.array([1.5e-6, 2.0e-6]),
        "helix_radius": np.array([0.14e-6, 0.2e-6]),
        "flagellum_length": np.array([4.6e-6, 6.0e-6]),
        "filament_radius": np.array([16e-9, 20e-9]),
    }
    got = _flagellum_matrices(rows, {"flagellum_model": "rft", "n_rft": 64}, Fluid())
    for i in range(2):
        flag = Flagellum(
            pitch=rows["pitch"][i],
            helix_radius=rows["helix_radius"][i],
            length=rows["flagellum_length"][i],
            filament_radius=rows["filament_radius"][i],
        )
        want = rft.centreline_resistance(flag, Fluid(), n=64, spin_drag=True)
        np.testing.assert_allclose(got[i], want, rtol=1e-12, atol=0)


@pytest.mark.slow
def test_kh_star_sweep_vs_critical_kh_and_failure_reason(tmp_path):
    """k_H* of a closed-form (spheroid + RFT, tangent hook) sweep vs `critical_kh` point by
    point; a k_range above k_H* gives 'stable over the whole scan grid' for every point."""
    from jaxflick import stability, swim

    opts = {
        "body_model": "spheroid",
        "flagellum_model": "rft",
        "hook_model": "tangent",
        "n_steps": 16,
        "n_scan": 4,
        "k_range": [0.3, 1.5],
    }
    pts = sw.grid(body_length=[2.4e-6, 4e-6], body_width=[1.0e-6])
    res = sw.sweep("kh_star", pts, options=opts, out_dir=tmp_path, progress=False)
    for i in range(2):
        body = CellBody(length=pts.columns["body_length"][i], width=1.0e-6)
        s = swim.Swimmer.from_params(
            body,
            Flagellum(),
            Fluid(),
            swim.LinearHook("tangent"),
            body_method="spheroid",
            flagellum_method="rft",
        )
        ref = stability.critical_kh(s, k_range=(0.3, 1.5), n_scan=4, n_steps=16)
        np.testing.assert_allclose(res.values["k_h_star"][i], ref.k_h, rtol=1e-9)
    high = sw.sweep("kh_star", pts, options={**opts, "k_range": [1.6, 2.0]}, progress=False)
    assert (high.result == 1).all() and np.isnan(high.values["k_h_star"]).all()
    assert high.reason[0].startswith("stable over the whole scan grid")


_TWO_PROCESS_SCRIPT = """
import sys
from jaxflick import sweep as sw
sw.initialize_distributed(sys.argv[3], num_processes=2, process_id=int(sys.argv[2]))
import numpy as np
pts = sw.grid(k_h=np.linspace(0.3, 2.0, 5), m=[0.0, 0.15, 0.4])
sw.sweep("end_angles", pts, options={"n_steps": 64}, out_dir=sys.argv[1], chunk_size=5,
         progress=False)
"""


@pytest.mark.validation
def test_two_processes_match_one_device(tmp_path):
    """Multi-host path on one machine: 2 processes x 2 host devices (jax.distributed,
    gloo) give the 1-device results; only process 0 writes the files."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = dict(os.environ)
    env["XLA_FLAGS"] = "--xla_force_host_platform_device_count=2"
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    out = tmp_path / "mh"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _TWO_PROCESS_SCRIPT, str(out), str(i), f"127.0.0.1:{port}"],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in (0, 1)
    ]
    for p in procs:
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
    settings = json.loads((out / "settings.json").read_text())
    assert settings["devices"] == 4 and settings["processes"] == 2
    rows = _read_csv(out / "results.csv")
    got = np.array([[float(r["theta_rad"]), float(r["phi_rad"])] for r in rows])
    ref = _run_on_devices(1, tmp_path / "d1")
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_hook_loads_stokes_matches_direct():
    """The Stokeslet path (host loop in `prepare`) at a coarse resolution vs direct calls."""
    from jaxflick import stokes

    res_kw = {"n_body": 200}  # a coarse body; the flagellum at its default (finest) mesh
    pts = sw.table({"body_length": [2.8e-6, 3.6e-6], "speed": [60e-6, 80e-6]})
    res = sw.sweep("hook_loads", pts, options=res_kw, progress=False)
    for i in range(2):
        body = CellBody(length=pts.columns["body_length"][i], width=1.2e-6)
        ref = stokes.loads_at_speed(body, Flagellum(), Fluid(), pts.columns["speed"][i], **res_kw)
        np.testing.assert_allclose(res.values["F_x"][i], ref.F_x, rtol=1e-12)
        np.testing.assert_allclose(res.values["M_x"][i], ref.M_x, rtol=1e-12)


def test_coupled_kh_star_sweep_calls_the_onset_search_per_geometry(tmp_path, monkeypatch):
    """The coupled onset quantity: one `flick.critical_kh` per distinct geometry, on the
    model of that geometry at the chosen resolution, its options passed through, a bracket
    failure and a non-convergence reported in their rows (the search itself, long, is
    `flick.critical_kh`'s own tests; here it is replaced by a stand-in with known values)."""
    from jaxflick import flick

    built, searched = [], []

    def fake_swimmer(*, body, flagellum, n_hook, n_flagellum, n_body):
        built.append((float(body.length), float(flagellum.pitch), n_hook, n_flagellum, n_body))
        return float(body.length)

    def fake_critical_kh(model, **kw):
        searched.append((model, kw))
        if model > 3.5e-6:
            raise flick.OnsetNotBracketedError("no bracket")
        if model < 2.5e-6:
            raise RuntimeError("no convergence")
        return types.SimpleNamespace(k_h=model * 1e5, frequency=model * 1e7)

    def fake_rigid_kh(swimmer):
        return types.SimpleNamespace(k_h=swimmer * 2e5)

    from jaxflick import stability

    monkeypatch.setattr(flick, "flick_swimmer", fake_swimmer)
    monkeypatch.setattr(flick, "critical_kh", fake_critical_kh)
    monkeypatch.setattr(flick, "rigid_flagellum_swimmer", lambda model: model)
    monkeypatch.setattr(stability, "critical_kh", fake_rigid_kh)
    lengths = [2.4e-6, 3.0e-6, 3.0e-6, 3.2e-6, 4.0e-6]  # one repeated geometry
    res = sw.sweep(
        "coupled_kh_star",
        {"body_length": lengths},
        options={"k_range": [0.3, 0.5], "n_steps": 12},
        out_dir=tmp_path,
        chunk_size=5,
        progress=False,
    )
    n_hook, n_flag, n_body = flick.RESOLUTIONS["small"]
    assert sorted({b[0] for b in built}) == [2.4e-6, 3.0e-6, 3.2e-6, 4.0e-6]
    assert len(built) == 4 and all(b[2:] == (n_hook, n_flag, n_body) for b in built)
    assert all(b[1] == Flagellum().pitch for b in built)  # Table I where not given
    assert all(kw == {"k_range": (0.3, 0.5), "n_steps": 12, "probe": None} for _, kw in searched)
    np.testing.assert_allclose(
        res.values["coupled_k_h_star"], [np.nan, 0.3, 0.3, 0.32, np.nan], rtol=1e-12
    )
    np.testing.assert_allclose(res.values["onset_frequency"], [np.nan, 30, 30, 32, np.nan])
    # the rigid k_H* of each geometry (a failed row's outputs are all NaN)
    np.testing.assert_allclose(res.values["rigid_k_h_star"], [np.nan, 0.6, 0.6, 0.64, np.nan])
    assert res.result.tolist() == [2, 0, 0, 0, 1]
    assert "bracket" in res.reason[4] and "converge" in res.reason[0]
    rows = _read_csv(tmp_path / "results.csv")
    assert float(rows[3]["coupled_k_h_star"]) == res.values["coupled_k_h_star"][3]
    assert rows[3]["onset_frequency_Hz"] and rows[4]["status"] == "failed"
    with pytest.raises(ValueError, match="resolution"):
        sw.sweep("coupled_kh_star", {"body_length": [3e-6]}, options={"resolution": "x"})
    # a bracket relative to each geometry's rigid k_H*
    searched.clear()
    res = sw.sweep(
        "coupled_kh_star",
        {"body_length": [3.0e-6, 3.2e-6]},
        options={"k_range_rigid": [1.1, 1.4]},
        progress=False,
    )
    assert [kw["k_range"] for _, kw in searched] == [
        pytest.approx((0.66, 0.84)),
        pytest.approx((1.1 * 0.64, 1.4 * 0.64)),
    ]
    for bad in (
        {"k_range_rigid": [1.4, 1.1]},
        {"k_range_rigid": [1.1, 1.4], "k_range": [0.3, 0.5]},
    ):
        with pytest.raises(ValueError, match="k_range"):
            sw.sweep("coupled_kh_star", {"body_length": [3e-6]}, options=bad, progress=False)
