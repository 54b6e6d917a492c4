"""Run tables: schema, validating loader (file/row/column in every error), synthetic stand-in."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxflick import runs

HEADER = "run_id,phase,body_length_um,body_width_um,speed_um_per_s"
GOOD = [
    "a1,pre-flick,3.1,1.2,60.0",
    "a2,post-flick,2.9,1.1,45.5",
]


def _write(tmp_path, lines, name="runs.csv"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def test_hand_written_real_table_loads_unchanged_in_si(tmp_path):
    path = _write(tmp_path, ["# source: my lab notebook", HEADER] + GOOD)
    r = runs.load_runs(path)
    assert r.run_id == ("a1", "a2")
    assert r.phase == ("pre-flick", "post-flick")
    np.testing.assert_array_equal(np.asarray(r.pre_flick), [True, False])
    np.testing.assert_allclose(r.body_length, [3.1e-6, 2.9e-6], rtol=1e-15)
    np.testing.assert_allclose(r.body_width, [1.2e-6, 1.1e-6], rtol=1e-15)
    np.testing.assert_allclose(r.speed, [60e-6, 45.5e-6], rtol=1e-15)
    assert r.flagellum_length is None
    assert not r.synthetic and r.source == "my lab notebook"


def test_si_headers_any_column_order_and_optional_flagellum(tmp_path):
    path = _write(
        tmp_path,
        [
            "speed_m_per_s,PHASE,run_id,body_width_m,body_length_nm,flagellum_length_um",
            "6e-5,Pre-Flick,x,1.2e-6,3100,4.5",
            "4.55e-5,post-flick,y,1.1e-6,2900,5.0",
        ],
    )
    r = runs.load_runs(path)
    np.testing.assert_allclose(r.body_length, [3.1e-6, 2.9e-6], rtol=1e-15)
    np.testing.assert_allclose(r.speed, [6e-5, 4.55e-5], rtol=1e-15)
    np.testing.assert_allclose(r.flagellum_length, [4.5e-6, 5.0e-6], rtol=1e-15)
    flag = r.flagella()
    assert flag.length.shape == (2,) and flag.pitch.shape == (2,)
    np.testing.assert_allclose(flag.length, [4.5e-6, 5.0e-6])


@pytest.mark.parametrize(
    "lines, match",
    [
        # missing column
        (
            ["run_id,phase,body_length_um,speed_um_per_s", "a,pre-flick,3,50"],
            r"row 0 \(header, line 1\): required column 'body_width'",
        ),
        # unreadable unit
        (
            ["run_id,phase,body_length_inch,body_width_um,speed_um_per_s"],
            r"row 0 \(header, line 1\), column 3 'body_length_inch': unit 'inch'",
        ),
        (
            ["run_id,phase,body_length,body_width_um,speed_um_per_s"],
            r"column 3 'body_length': unit ''",
        ),
        # unknown column
        (
            ["run_id,phase,body_length_um,body_width_um,speed_um_per_s,colour"],
            r"column 6 'colour': unknown column",
        ),
        # negative value
        (
            [HEADER, GOOD[0], "a2,post-flick,-2.9,1.1,45"],
            r"row 2 \(line 3\), column 'body_length_um': value '-2.9' is invalid",
        ),
        # non-finite value
        (
            [HEADER, "a1,pre-flick,3.1,1.2,nan"],
            r"row 1 \(line 2\), column 'speed_um_per_s': value 'nan' is invalid",
        ),
        ([HEADER, "a1,pre-flick,3.1,inf,60"], r"row 1 \(line 2\), column 'body_width_um'"),
        # not a number
        ([HEADER, "a1,pre-flick,3.1,1.2,fast"], r"column 'speed_um_per_s': value 'fast' is not"),
        # zero
        ([HEADER, "a1,pre-flick,3.1,0,60"], r"column 'body_width_um': value '0' is invalid"),
        # duplicate id
        (
            [HEADER, GOOD[0], GOOD[1], "a1,post-flick,3.0,1.0,50"],
            r"row 3 \(line 4\), column 'run_id': duplicate run id 'a1' \(also row 1\)",
        ),
        # unknown phase
        (
            [HEADER, "a1,during-flick,3.1,1.2,60"],
            r"row 1 \(line 2\), column 'phase': unknown phase 'during-flick'",
        ),
        # wrong field count
        ([HEADER, "a1,pre-flick,3.1,1.2"], r"row 1 \(line 2\): has 4 fields"),
        # width > length
        ([HEADER, "a1,pre-flick,1.0,1.2,60"], r"row 1 \(line 2\).*width .* exceeds length"),
        # implausible magnitude (um written into an SI column)
        (
            ["run_id,phase,body_length_m,body_width_um,speed_um_per_s", "a,pre-flick,3.1,1.2,60"],
            r"column 'body_length_m'.*exceeds the plausible maximum",
        ),
        # optional column present but empty
        (
            [HEADER + ",flagellum_length_um", "a1,pre-flick,3.1,1.2,60,"],
            r"column 'flagellum_length_um': empty value",
        ),
        # duplicate quantity
        (
            ["run_id,phase,body_length_um,body_length_m,body_width_um,speed_um_per_s"],
            r"quantity 'body_length' already given",
        ),
        # header only
        ([HEADER], r"no data rows"),
    ],
)
def test_every_bad_entry_names_file_row_and_column(tmp_path, lines, match):
    path = _write(tmp_path, lines, name="bad_runs.csv")
    with pytest.raises(ValueError, match=match) as err:
        runs.load_runs(path)
    assert "bad_runs.csv" in str(err.value)


def test_missing_file_is_a_value_error(tmp_path):
    with pytest.raises(ValueError, match="not a readable file"):
        runs.load_runs(tmp_path / "nope.csv")


def test_runs_module_is_vmappable_and_batches_cell_bodies():
    r = runs.synthetic_runs(n_pre=3, n_post=2)
    bodies = r.bodies()
    assert bodies.length.shape == (5,)
    aspect = jax.vmap(lambda b: b.a / b.b)(bodies)
    np.testing.assert_allclose(aspect, np.asarray(r.body_length / r.body_width), rtol=1e-14)
    doubled = jax.vmap(lambda x: x.speed * 2)(r)
    np.testing.assert_allclose(doubled, 2 * np.asarray(r.speed))
    sub = r.take([4, 0])
    assert sub.run_id == (r.run_id[4], r.run_id[0]) and sub.synthetic
    assert jnp.asarray(sub.pre_flick).tolist() == [False, True]


def test_synthetic_generator_follows_its_documented_distributions():
    r = runs.synthetic_runs(seed=7, n_pre=200, n_post=200)
    assert r.synthetic and "SYNTHETIC" in r.source and r.flick is None
    length, width, speed = (np.asarray(x) * 1e6 for x in (r.body_length, r.body_width, r.speed))
    # Table I: 3.2 +- 0.5 and 1.2 +- 0.1 um (truncated at 2 sd: sd shrinks to 0.88 sd)
    assert abs(length.mean() - 3.2) < 4 * 0.5 / np.sqrt(400)
    assert abs(width.mean() - 1.2) < 4 * 0.1 / np.sqrt(400)
    assert 0.8 * 0.5 < length.std() < 0.95 * 0.5
    assert np.all(np.abs(length - 3.2) <= 1.0 + 1e-4) and np.all(np.abs(width - 1.2) <= 0.2 + 1e-4)
    # speeds: log-normal, median 50 um/s, sd 0.5 of the log, truncated at 2 sd
    log_u = np.log(speed)
    assert abs(np.median(speed) - 50.0) < 0.15 * 50.0
    assert 0.8 * 0.5 < log_u.std() < 0.95 * 0.5
    assert np.all(np.abs(log_u - np.log(50.0)) <= 1.0 + 1e-4)
    assert np.sum(np.asarray(r.pre_flick)) == 200
    # deterministic for a seed, different for another
    again = runs.synthetic_runs(seed=7, n_pre=200, n_post=200)
    np.testing.assert_array_equal(np.asarray(again.speed), np.asarray(r.speed))
    other = runs.synthetic_runs(seed=8, n_pre=200, n_post=200)
    assert not np.array_equal(np.asarray(other.speed), np.asarray(r.speed))


def test_shipped_csv_says_synthetic_and_keeps_its_truth_in_the_header():
    text = runs.synthetic_csv_path().read_text()
    assert "# synthetic: true" in text and "NOT MEASUREMENTS" in text
    assert "# truth.EI_u:" in text and "# truth.criterion:" in text
    table = runs.load_synthetic_runs()
    assert table.synthetic and table.flick is not None
    assert runs.read_metadata(runs.synthetic_csv_path())["truth.criterion"] in ("dynamic", "euler")


def test_flick_column_loads_and_bad_values_name_the_cell(tmp_path):
    path = _write(tmp_path, [HEADER + ",flick", GOOD[0] + ",no", GOOD[1] + ",Yes"])
    r = runs.load_runs(path)
    assert r.flick.tolist() == [False, True] and r.flicked.tolist() == [False, True]
    plain = runs.load_runs(_write(tmp_path, [HEADER] + GOOD, name="plain.csv"))
    assert plain.flick is None and plain.flicked.tolist() == [True, False]
    bad = _write(tmp_path, [HEADER + ",flick", GOOD[0] + ",maybe"], name="bad.csv")
    with pytest.raises(ValueError, match=r"bad.csv, row 1 \(line 2\), column 'flick': flick"):
        runs.load_runs(bad)
    runs.write_runs_csv(r, tmp_path / "rt.csv")
    assert runs.load_runs(tmp_path / "rt.csv").flick.tolist() == [False, True]


def test_write_then_load_round_trips(tmp_path):
    r = runs.synthetic_runs(seed=3, n_pre=2, n_post=3)
    runs.write_runs_csv(r, tmp_path / "rt.csv")
    back = runs.load_runs(tmp_path / "rt.csv")
    assert back.run_id == r.run_id and back.synthetic and back.source == r.source
    np.testing.assert_array_equal(np.asarray(back.speed), np.asarray(r.speed))


def test_generator_rejects_bad_sizes():
    with pytest.raises(ValueError, match="n_pre = 0"):
        runs.synthetic_runs(n_pre=0)
    with pytest.raises(ValueError, match="seed = -1"):
        runs.synthetic_runs(seed=-1)
