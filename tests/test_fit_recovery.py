"""Stiffness fits on synthetic labels of known truth: profile intervals and bounds, criterion
comparison, threshold speeds, the synthetic-table generator, and one small recovery."""

import math

import numpy as np
import pytest

from jaxflick import fit, hook, runs
from jaxflick.fit import _synthetic

L_H = 100e-9


def kh_star_fixture(length, width):
    """TEST FIXTURE ONLY (not physics): a smooth stand-in for k_H*(2a, 2b), so that these
    tests exercise the statistics without the Floquet computation."""
    return 0.55 * (np.asarray(length) / 3.2e-6) ** 0.3 * (np.asarray(width) / 1.2e-6) ** -0.2


def _table(n, seed, ei_u, ei_w, criterion, load_error=0.15, noise=0.0):
    """n synthetic runs with 1D-model loads, labels drawn at the truth (ei_u, ei_w)."""
    r = runs.synthetic_runs(seed=seed, n_pre=n // 2, n_post=n - n // 2)
    ld = fit.hook_loads(r, model="rft")
    ks = kh_star_fixture(r.body_length, r.body_width) if criterion == "dynamic" else None
    flick, m = fit.label_runs(
        r,
        ld,
        ks,
        ei_u=ei_u,
        ei_w=ei_w,
        criterion=criterion,
        noise=noise,
        load_error=load_error,
        rng=np.random.default_rng(seed),
    )
    data = fit.FitData.from_runs(r, np.abs(ld.M_x), ld.F_x, unstable=flick.astype(float))
    return data, ks, m, r, ld


@pytest.mark.parametrize(
    "criterion, truth", [("dynamic", (2e-26, 5e-26)), ("euler", (7e-27, 1.5e-26))]
)
@pytest.mark.validation
def test_one_small_recovery_contains_the_truth(criterion, truth):
    """120 runs, labels drawn by the criterion at a known truth with 15 % load errors: both
    stiffnesses come out as values whose 95 % profile intervals contain the truth."""
    data, ks, _, _, _ = _table(120, 3, *truth, criterion)
    res = fit.fit_stiffness(data, criterion=criterion, kh_star=ks)
    for name, t in zip(("EI_u", "EI_w"), truth):
        p = res.interval(name)
        print(f"{criterion} {name}: {p.describe()}; truth {t:.3g}")
        assert p.kind == "value"
        assert p.interval_95[0] < t < p.interval_95[1]
        assert p.interval_95[0] < p.interval_68[0] < p.estimate < p.interval_68[1]
        assert p.interval_68[1] < p.interval_95[1]
        assert abs(math.log(p.estimate / t)) < 0.5


@pytest.mark.validation
def test_profile_interval_matches_laplace_for_many_runs():
    """Asymptotically (n = 600) the profile-likelihood 68 % interval in log EI is +-1 Laplace
    sd (the weak EI prior, 2.3 e-folds wide, barely moves it). Tolerance 15 %."""
    data, ks, _, _, _ = _table(600, 4, 3e-26, 5e-26, "dynamic")
    res = fit.fit_stiffness(data, kh_star=ks)
    for i, name in enumerate(("EI_u", "EI_w")):
        p = res.interval(name)
        half = 0.5 * math.log(p.interval_68[1] / p.interval_68[0])
        sd = math.sqrt(float(res.covariance[i, i]))
        print(f"{name}: profile half-width {half:.4f}, laplace sd {sd:.4f}")
        assert half == pytest.approx(sd, rel=0.15)
        assert p.estimate == pytest.approx(res.get(name), rel=0.1)


def test_phase_labels_give_bounds_not_values():
    """Every pre-flick run flicked, no post-flick run did: EI_u is bounded from above and EI_w
    from below only; the fit reports bounds (no value), beyond the label-consistent limits."""
    data, ks, _, r, ld = _table(40, 5, 3e-26, 5e-26, "dynamic")
    data = fit.FitData.from_runs(r, np.abs(ld.M_x), ld.F_x)  # labels = phases
    res = fit.fit_stiffness(data, kh_star=ks)
    u, w = res.interval("EI_u"), res.interval("EI_w")
    assert u.kind == "upper bound" and w.kind == "lower bound"
    assert math.isnan(u.estimate) and math.isnan(w.estimate)
    labels = dict(res.label_interval)
    assert u.interval_95[0] == 0.0 and u.interval_95[1] > labels["EI_u"][1]
    assert w.interval_95[1] == math.inf and w.interval_95[0] < labels["EI_w"][0]
    s = res.summary()["parameters"]
    assert s["EI_u"]["kind"] == "upper bound" and s["EI_u"]["estimate"] is None
    assert "upper bound only" in res.table() and "lower bound only" in res.table()
    assert "measured" not in str(s)  # no comparison with the paper's EI from a fit


@pytest.mark.validation
def test_compare_criteria_favours_the_criterion_that_drew_the_labels():
    """Loads with force and torque varied independently over wide ranges (so that the force
    term of the Euler criterion matters: with the hook's own loads F/F_cr is small and the
    two criteria nearly coincide), 300 runs, sharp labels drawn by one criterion: the
    likelihood ratio favours it, and its value and sd are the Vuong sums over runs."""
    rng = np.random.default_rng(6)
    r = runs.synthetic_runs(seed=6, n_pre=150, n_post=150)
    ld = fit.HookLoads(rng.uniform(0.1e-12, 8e-12, r.n), rng.uniform(300e-21, 1300e-21, r.n))
    ks = kh_star_fixture(r.body_length, r.body_width)
    for truth_crit, truth in (("dynamic", (2e-26, 4e-26)), ("euler", (1e-26, 1.5e-26))):
        flick, _ = fit.label_runs(
            r,
            ld,
            ks,
            ei_u=truth[0],
            ei_w=truth[1],
            criterion=truth_crit,
            noise=0.0,
            load_error=0.05,
            rng=rng,
        )
        data = fit.FitData.from_runs(r, ld.M_x, ld.F_x, unstable=flick.astype(float))
        dyn = fit.fit_stiffness(data, criterion="dynamic", kh_star=ks, profile=False)
        eu = fit.fit_stiffness(data, criterion="euler", profile=False)
        c = fit.compare_criteria(dyn, eu)
        d = np.asarray(dyn.loglik) - np.asarray(eu.loglik)
        assert c.log_ratio == pytest.approx(float(d.sum()), rel=1e-12)
        assert c.sd == pytest.approx(math.sqrt(d.size) * float(np.std(d, ddof=1)), rel=1e-12)
        print(f"labels by {truth_crit}: log LR {c.log_ratio:+.2f} +- {c.sd:.2f} -> {c.favoured}")
        assert c.favoured == truth_crit


def test_threshold_speeds_meet_the_criteria():
    f, m, u, ks, ei = 1.7e-12, 2.5e-18, 70e-6, 0.55, 3.6e-26
    t = fit.threshold_speeds(f, m, u, ks, ei)
    q = t.euler_speed / u
    assert float(hook.euler_criterion(q * f, q * m, ei, L_H)) == pytest.approx(1.0, rel=1e-12)
    assert t.euler_torque == pytest.approx(q * m, rel=1e-12)
    assert ei / (t.dynamic_torque * L_H) == pytest.approx(ks, rel=1e-12)
    assert t.dynamic_speed == pytest.approx(u * t.dynamic_torque / m, rel=1e-12)
    assert t.euler_value == pytest.approx(float(hook.euler_criterion(f, m, ei, L_H)), rel=1e-12)
    assert float(fit.euler_inv_kh(0.0)) == pytest.approx(2 * math.pi)
    with pytest.raises(ValueError, match="kh_star = -1"):
        fit.threshold_speeds(f, m, u, -1.0, ei)


def test_label_noise_rates():
    """No load error, no flips: labels are the criterion's verdicts; a flip rate of 0.3
    flips 0.3 of them (n = 400, within 4 binomial sd)."""
    data, _, m, r, ld = _table(400, 7, 2e-26, 4e-26, "dynamic", load_error=0.0)
    np.testing.assert_array_equal(np.asarray(data.unstable) > 0.5, m > 0)
    flick, m2 = fit.label_runs(
        r,
        ld,
        kh_star_fixture(r.body_length, r.body_width),
        ei_u=2e-26,
        ei_w=4e-26,
        criterion="dynamic",
        noise=0.3,
        load_error=0.0,
        rng=np.random.default_rng(1),
    )
    rate = float(np.mean(flick != (m2 > 0)))
    assert abs(rate - 0.3) < 4 * math.sqrt(0.3 * 0.7 / 400)
    with pytest.raises(ValueError, match="noise = 0.6"):
        fit.label_runs(
            r,
            ld,
            None,
            ei_u=1e-26,
            ei_w=1e-26,
            criterion="euler",
            noise=0.6,
            load_error=0.1,
            rng=np.random.default_rng(0),
        )


def test_synthetic_table_writes_its_truth_out_of_the_fits_reach(tmp_path):
    text = fit.synthetic_csv_text(criterion="euler", ei_u=8e-27, ei_w=2e-26, n_runs=10, seed=3)
    path = tmp_path / "syn.csv"
    path.write_text(text)
    assert "# truth.EI_u: 8e-27" in text and "# generator.noise: 0.0" in text
    table = runs.load_runs(path)
    assert table.synthetic and table.flick is not None
    truth = fit.read_truth(path)
    assert truth["criterion"] == "euler" and truth["EI_u"] == 8e-27 and truth["EI_w"] == 2e-26
    # what the fit receives holds no trace of the truth
    data = fit.FitData.from_runs(table, np.ones(10) * 1e-18, np.ones(10) * 1e-12)
    assert "8e-27" not in repr(data) and not hasattr(table, "truth")
    st = fit.synthetic_table(8e-27, 2e-26, criterion="euler", n_runs=10, seed=3)
    np.testing.assert_array_equal(np.asarray(table.flick), np.asarray(st.runs.flick))
    np.testing.assert_array_equal(np.asarray(table.speed), np.asarray(st.runs.speed))
    with pytest.raises(ValueError, match="no '# truth"):
        fit.read_truth(runs.synthetic_csv_path().parent.parent.parent / "README.md")
    with pytest.raises(ValueError, match=r"ei_u = 1e-20 N m\^2 is invalid"):
        fit.synthetic_table(1e-20, 1e-26, criterion="euler")


@pytest.mark.validation
def test_small_recovery_study_summarizes_coverage_and_bias():
    st = fit.recovery_study(4, criterion="euler", n_runs=60, ei_range=(3e-27, 3e-26), seed=1)
    assert st.truth.shape == (4, 2) and st.interval_95.shape == (4, 2, 2)
    inside = (st.interval_95[..., 0] <= st.truth) & (st.truth <= st.interval_95[..., 1])
    assert st.coverage_95 == pytest.approx(float(np.mean(inside)))
    val = st.kind == "value"
    assert np.all(np.isnan(st.estimate[~val])) and np.all(np.isfinite(st.estimate[val]))
    if val.any():
        err = np.log10(st.estimate[val] / st.truth[val])
        assert st.bias_log10 == pytest.approx(float(np.mean(err)))
    with pytest.raises(ValueError, match="pool_kh_star"):
        fit.recovery_study(1, criterion="dynamic")


def test_shipped_settings_are_what_the_header_says():
    meta = runs.read_metadata(runs.synthetic_csv_path())
    s = _synthetic.SHIPPED
    assert float(meta["truth.ei_u"]) == s["ei_u"] and float(meta["truth.ei_w"]) == s["ei_w"]
    assert meta["truth.criterion"] == s["criterion"] and int(meta["generator.seed"]) == s["seed"]
    table = runs.load_synthetic_runs()
    assert table.n == s["n_runs"] and table.flick is not None
    # geometry and speeds are the unlabelled draw of the same seed
    draw = runs.synthetic_runs(s["seed"], (s["n_runs"] + 1) // 2, s["n_runs"] // 2)
    np.testing.assert_array_equal(np.asarray(table.speed), np.asarray(draw.speed))
    np.testing.assert_array_equal(np.asarray(table.body_length), np.asarray(draw.body_length))


@pytest.mark.slow
def test_shipped_csv_is_byte_for_byte_the_generator_output(tmp_path):
    from jaxflick import cli

    out = tmp_path / "regen.csv"
    assert cli.main(["synth", "--out", str(out)]) == 0
    assert out.read_bytes() == runs.synthetic_csv_path().read_bytes()
    assert cli.main(["synth", "--check"]) == 0


@pytest.mark.slow
def test_recovery_study_coverage_is_nominal():
    """60 tables per criterion (as benchmarks/fit_recovery.py), truths log-uniform over a
    decade, 60 runs each (bodies from a pool of 48 with their own Floquet k_H*): the 68 % and
    95 % intervals contain the truth within 10 points of nominal; the bias is below 0.05
    decades."""
    pool = runs.synthetic_runs(0, 24, 24)
    ks = fit.run_kh_star(pool, **fit.KH_SETTINGS)
    for crit, rng in (("dynamic", (1e-26, 1e-25)), ("euler", (3e-27, 3e-26))):
        st = fit.recovery_study(
            60, criterion=crit, ei_range=rng, pool=pool, pool_kh_star=ks, seed=11
        )
        print(
            f"{crit}: coverage 68 % {st.coverage_68:.3f}, 95 % {st.coverage_95:.3f}, "
            f"bias {st.bias_log10:+.4f} decades, values {int(np.sum(st.kind == 'value'))}/120"
        )
        assert abs(st.coverage_68 - 0.68) <= 0.10 and abs(st.coverage_95 - 0.95) <= 0.10
        assert abs(st.bias_log10) < 0.05
