"""Stiffness fitting: gradients vs finite differences, Laplace vs FD Hessian, recovery of a
known stiffness, thresholds and label intervals against closed forms, bad input."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import fd_jvp

from jaxflick import fit, hook, runs

L_H = 100e-9


def kh_star_fixture(length, width):
    """TEST FIXTURE ONLY (not physics): a smooth stand-in for k_H*(2a, 2b) of the stability
    module, of the right size (0.552 at the Table I mean body) and gently size dependent."""
    return 0.552 * (length / 3.2e-6) ** 0.3 * (width / 1.2e-6) ** -0.2


def euler_reference(force, torque, EI, length):
    """Independent Greenhill formula (REFERENCES.md) to check the hook module's one."""
    return force / (math.pi**2 * EI / length**2) + (torque / (2 * math.pi * EI / length)) ** 2


def _problem(n, seed, ei_pre, ei_post, beta=None, criterion="dynamic"):
    """Loads in the paper's ranges, labels drawn from the logistic model (beta=None: exact)."""
    rng = np.random.default_rng(seed)
    r = runs.synthetic_runs(seed=seed, n_pre=n // 2, n_post=n - n // 2)
    torque = rng.uniform(700e-21, 2900e-21, n)
    force = rng.uniform(0.4e-12, 1.7e-12, n)
    ks = np.asarray(kh_star_fixture(r.body_length, r.body_width))
    pre = np.asarray(r.pre_flick)
    ei = np.where(pre, ei_pre, ei_post)
    if criterion == "dynamic":
        m = np.log(torque * L_H * ks / ei)
    else:
        m = np.log(euler_reference(force, torque, ei, L_H))
    if beta is None:
        y = (m > 0).astype(float)
    else:
        y = (rng.uniform(size=n) < 1 / (1 + np.exp(-beta * m))).astype(float)
    data = fit.FitData(torque=torque, force=force, unstable=y, pre_flick=pre)
    return data, ks, r


def test_euler_criterion_of_hook_module_matches_greenhill():
    f, m, ei = 1.2e-12, 1500e-21, 3.6e-26
    assert float(hook.euler_criterion(f, m, ei, L_H)) == pytest.approx(
        euler_reference(f, m, ei, L_H), rel=1e-13
    )


@pytest.mark.parametrize("criterion", ["dynamic", "euler"])
@pytest.mark.parametrize("stiffness", ["two", "single"])
def test_objective_gradient_matches_finite_differences(criterion, stiffness):
    data, ks, _ = _problem(40, 1, 5e-26, 2e-25, beta=4.0)
    kw = dict(
        criterion=criterion, kh_star=ks if criterion == "dynamic" else None, stiffness=stiffness
    )
    p = (2 if stiffness == "two" else 1) + 1
    theta = jnp.asarray(np.random.default_rng(2).normal(0, 0.5, p))
    f = lambda t: fit.negative_log_posterior(t, data, **kw)
    g = jax.grad(f)(theta)
    for k in range(3):
        v = jnp.asarray(np.random.default_rng(10 + k).normal(size=p))
        fd = fd_jvp(f, theta, v)
        assert float(g @ v) == pytest.approx(float(fd), rel=1e-6, abs=1e-8)


@pytest.mark.validation
def test_gradient_flows_through_a_callable_kh_star_of_fitted_parameters():
    data, _, r = _problem(40, 3, 5e-26, 2e-25, beta=4.0)
    length, width = r.body_length, r.body_width

    def kh_star(ei_run, extra):
        # k_H* depending on geometry, on the run's own EI and on an extra fitted exponent
        return (
            kh_star_fixture(length, width)
            * (length / 3.2e-6) ** extra["p"]
            * (1.0 + 0.1 * jnp.tanh(jnp.log(ei_run / 1e-25)))
        )

    kw = dict(kh_star=kh_star, extra_init={"p": jnp.asarray(0.2)})
    theta = jnp.asarray([0.3, -0.4, 1.2, 0.25])
    f = lambda t: fit.negative_log_posterior(t, data, **kw)
    g = jax.grad(f)(theta)
    assert abs(float(g[3])) > 1e-3  # the extra parameter really enters the objective
    for k in range(3):
        v = jnp.asarray(np.random.default_rng(20 + k).normal(size=4))
        assert float(g @ v) == pytest.approx(float(fd_jvp(f, theta, v)), rel=1e-6, abs=1e-8)
    res = fit.fit_stiffness(data, profile=False, **kw, prior=fit.Prior(extra_sd=0.5))
    assert res.converged and res.names == ("EI_u", "EI_w", "sharpness", "extra[0]")


@pytest.mark.validation
def test_laplace_hessian_matches_finite_differences_of_the_gradient():
    data, ks, _ = _problem(40, 4, 5e-26, 2e-25, beta=4.0)
    res = fit.fit_stiffness(data, profile=False, kh_star=ks)
    grad = jax.grad(lambda t: fit.negative_log_posterior(t, data, kh_star=ks))
    h_fd = np.stack([fd_jvp(grad, res.theta, e) for e in np.eye(3)])
    cov_fd = np.linalg.inv(0.5 * (h_fd + h_fd.T))
    np.testing.assert_allclose(np.asarray(res.covariance), cov_fd, rtol=1e-5)
    assert float(res.hessian_min_eig) > 0
    assert float(jnp.linalg.norm(grad(res.theta))) < 1e-6  # = 10 x the default tol


def test_recovers_two_known_stiffnesses_from_noisy_labels():
    """n = 400 runs, labels drawn from the logistic model with EI_u = 3.6e-26, EI_w = 2.2e-25,
    beta = 5. Tolerance: each fitted value within 3 Laplace sd and 20 % of the truth."""
    true = {"EI_u": 3.6e-26, "EI_w": 2.2e-25, "sharpness": 5.0}
    data, ks, _ = _problem(400, 5, true["EI_u"], true["EI_w"], beta=5.0)
    res = fit.fit_stiffness(data, profile=False, kh_star=ks, n_bootstrap=40, seed=1)
    for name, t in true.items():
        v, sd = res.get(name), res.laplace_sd(name)
        print(
            f"recovery {name}: fitted {v:.4g} +- {sd:.2g} (laplace), "
            f"+- {res.bootstrap_sd(name):.2g} (bootstrap); true {t:.4g}"
        )
        assert abs(v - t) < 3 * sd
        tol = 0.2 if name.startswith("EI") else 0.5
        assert abs(v / t - 1) < tol
        # bootstrap and Laplace agree on the size of the uncertainty (factor 2)
        assert 0.5 < res.bootstrap_sd(name) / sd < 2.0
    assert bool(np.all(np.asarray(res.bootstrap_converged)))


def test_recovers_a_single_stiffness_with_the_euler_criterion():
    data, _, _ = _problem(400, 6, 2.5e-26, 2.5e-26, beta=5.0, criterion="euler")
    res = fit.fit_stiffness(data, profile=False, criterion="euler", stiffness="single")
    v, sd = res.get("EI"), res.laplace_sd("EI")
    print(f"recovery euler EI: fitted {v:.4g} +- {sd:.2g}; true 2.5e-26")
    assert abs(v - 2.5e-26) < 3 * sd and abs(v / 2.5e-26 - 1) < 0.15


def test_separable_labels_sharpness_set_by_prior_and_value_inside_label_interval():
    """Exact labels: the MLE sharpness diverges; with the weak prior it stays finite and grows
    as the prior on it is widened, while EI stays inside the label-consistent interval."""
    data, ks, _ = _problem(400, 7, 8e-26, 8e-26)  # one stiffness decides every label
    narrow = fit.fit_stiffness(data, profile=False, kh_star=ks, stiffness="single")
    wide = fit.fit_stiffness(
        data, kh_star=ks, stiffness="single", prior=fit.Prior(log_sharpness_sd=3.0), profile=False
    )
    ((name, (lo, hi)),) = narrow.label_interval
    assert name == "EI" and 0 < lo < 8e-26 < hi
    for res in (narrow, wide):
        assert res.misclassified == 0
        assert lo < res.get("EI") < hi
    assert wide.get("sharpness") > 2 * narrow.get("sharpness") > 2 * 5.0
    s = narrow.summary()["parameters"]["EI"]
    assert s["label_bound"] == "labels bound it on both sides"


@pytest.mark.validation
def test_phase_labels_give_one_sided_bounds_and_say_so():
    """The usual labels (all pre-flick unstable, all post-flick stable) only bound EI_u from
    above and EI_w from below; the fit reports that the value is prior-dominated."""
    data, ks, r = _problem(40, 8, 5e-26, 2e-25)
    data = fit.FitData.from_runs(r, data.torque, data.force)
    res = fit.fit_stiffness(data, kh_star=ks, n_bootstrap=8)
    t = np.asarray(data.torque) * L_H * ks
    pre = np.asarray(data.pre_flick)
    intervals = dict(res.label_interval)
    assert intervals["EI_u"] == (0.0, pytest.approx(t[pre].min(), rel=1e-9))
    assert intervals["EI_w"] == (pytest.approx(t[~pre].max(), rel=1e-9), math.inf)
    assert res.get("EI_u") < t[pre].min() and res.get("EI_w") > t[~pre].max()
    s = res.summary()
    assert s["synthetic"] is True  # fed by the synthetic run table
    assert "upper bound only" in s["parameters"]["EI_u"]["label_bound"]
    assert "lower bound only" in s["parameters"]["EI_w"]["label_bound"]
    assert s["parameters"]["EI_u"]["kind"] == "upper bound"
    assert s["parameters"]["EI_w"]["kind"] == "lower bound"
    assert "SYNTHETIC" in res.table()


def test_thresholds_match_closed_forms():
    data, ks, _ = _problem(40, 9, 5e-26, 2e-25)
    theta = jnp.zeros(3)
    t_dyn = fit.threshold_stiffness(theta, data, kh_star=ks)
    np.testing.assert_allclose(t_dyn, np.asarray(data.torque) * L_H * ks, rtol=1e-12)
    t_eu = np.asarray(fit.threshold_stiffness(theta, data, criterion="euler"))
    np.testing.assert_allclose(
        euler_reference(np.asarray(data.force), np.asarray(data.torque), t_eu, L_H), 1.0, rtol=1e-12
    )
    # quadratic closed form: EI^2 - (F L^2/pi^2) EI - M^2 L^2/(4 pi^2) = 0
    b = np.asarray(data.force) * L_H**2 / math.pi**2
    c = (np.asarray(data.torque) * L_H) ** 2 / (4 * math.pi**2)
    np.testing.assert_allclose(t_eu, 0.5 * (b + np.sqrt(b**2 + 4 * c)), rtol=1e-12)
    # margins change sign exactly at the threshold
    m = fit.margins(
        jnp.asarray([math.log(t_eu[0] / fit.EI_SCALE) * 1.0, 0.0, 0.0]), data, criterion="euler"
    )
    assert abs(float(m[0])) < 1e-12


def test_euler_string_and_callable_agree():
    data, _, _ = _problem(40, 10, 1e-26, 1e-26, beta=4.0, criterion="euler")
    for theta in ([0.1, -0.2, 1.0], [-1.0, 0.5, 2.0]):
        a = fit.negative_log_posterior(jnp.asarray(theta), data, criterion="euler")
        b = fit.negative_log_posterior(jnp.asarray(theta), data, criterion=euler_reference)
        assert float(a) == pytest.approx(float(b), rel=1e-12)


def test_mislabel_rate_enters_the_likelihood_as_a_floor():
    """With a mislabel rate e the probability of either label is at least e: a run that the
    criterion calls certainly stable but that flicked costs at most -log(e)."""
    data, ks, _ = _problem(40, 13, 5e-26, 2e-25, beta=4.0)
    theta = jnp.asarray([8.0, 8.0, math.log(50.0)])  # huge EI: every margin very negative
    kw = dict(kh_star=ks, prior=fit.Prior(log10_ei_sd=1e6, log_sharpness_sd=1e6))
    e = 0.05
    nlp = float(fit.negative_log_posterior(theta, data, mislabel=e, **kw))
    n1 = float(np.sum(np.asarray(data.unstable)))
    expected = -(n1 * math.log(e) + (data.n - n1) * math.log(1 - e))
    assert nlp == pytest.approx(expected, rel=1e-6)


def test_fixed_sharpness_has_no_sharpness_parameter():
    data, ks, _ = _problem(40, 11, 5e-26, 2e-25, beta=4.0)
    res = fit.fit_stiffness(data, profile=False, kh_star=ks, sharpness=4.0)
    assert res.names == ("EI_u", "EI_w")
    assert res.covariance.shape == (2, 2)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(criterion="static"), "criterion = 'static' is invalid"),
        (dict(stiffness="three"), "stiffness = 'three' is invalid"),
        (dict(kh_star=np.ones(3)), r"kh_star has shape \(3,\)"),
        (dict(kh_star=-np.ones(10)), "kh_star = -1.0 is invalid"),
        (dict(), "kh_star is required"),
        (dict(criterion="euler", sharpness=-1.0), "sharpness = -1.0 is invalid"),
        (dict(criterion="euler", n_bootstrap=-2), "n_bootstrap = -2 is invalid"),
        (dict(criterion="euler", mislabel=0.5), "mislabel = 0.5 is invalid"),
    ],
)
def test_bad_options_are_value_errors(kwargs, match):
    kwargs = dict(kwargs, profile=False)
    data, _, _ = _problem(10, 12, 5e-26, 2e-25)
    with pytest.raises(ValueError, match=match):
        fit.fit_stiffness(data, **kwargs)


def test_bad_data_is_a_value_error():
    with pytest.raises(ValueError, match="FitData.torque = -1e-18"):
        fit.FitData(torque=[-1e-18], force=[1e-12], unstable=[1.0], pre_flick=[True])
    with pytest.raises(ValueError, match="only 0.0 and 1.0"):
        fit.FitData(torque=[1e-18], force=[1e-12], unstable=[0.5], pre_flick=[True])
    with pytest.raises(ValueError, match=r"FitData.force has shape \(2,\)"):
        fit.FitData(torque=[1e-18], force=[1e-12, 1e-12], unstable=[1.0], pre_flick=[True])


@pytest.mark.slow
def test_gradient_through_stability_kh_star_batch_matches_finite_differences():
    """k_H* from `stability.critical_kh_batch` as a callable of a fitted parameter (a scale of
    the body resistance, s = exp(extra)): the fit objective's derivative goes through the
    implicit derivative of the Floquet root; checked against central differences."""
    from jaxflick import Fluid, stability, stokes
    from jaxflick.params import CellBody, Flagellum
    from jaxflick.swim import Swimmer

    r = runs.synthetic_runs(seed=2, n_pre=1, n_post=1)
    fluid = Fluid()
    rb = jax.vmap(lambda b: stokes.spheroid_resistance(b, fluid, gap=0.0))(r.bodies())
    template = Swimmer.from_params(CellBody(), Flagellum(), fluid, body_method="spheroid")

    def kh_star(ei_run, extra):
        del ei_run
        return stability.critical_kh_batch(template, rb * jnp.exp(extra), n_scan=4, n_steps=16)

    data = fit.FitData.from_runs(r, np.array([1500e-21, 1500e-21]), np.array([1e-12, 1e-12]))
    kw = dict(kh_star=kh_star, extra_init=jnp.asarray(0.0))
    f = lambda t: fit.negative_log_posterior(t, data, **kw)
    theta = jnp.asarray([0.0, 0.5, 1.0, 0.1])
    e = jnp.asarray([0.0, 0.0, 0.0, 1.0])
    # stability's root loop is forward-differentiable only: forward mode here, as the fit does
    g = jax.jacfwd(f)(theta)
    fd = fd_jvp(f, theta, e, rel_step=1e-4)
    print(f"d objective / d extra: implicit {float(g[3]):.6g}, central difference {float(fd):.6g}")
    assert abs(float(g[3])) > 1e-4
    assert float(g[3]) == pytest.approx(float(fd), rel=1e-4)
    res = fit.fit_stiffness(
        data, profile=False, **kw, gradient="forward", prior=fit.Prior(extra_sd=0.3)
    )
    assert res.converged and float(res.hessian_min_eig) > 0


@pytest.mark.validation
def test_forward_mode_gradient_option_gives_the_same_fit():
    data, ks, _ = _problem(40, 4, 5e-26, 2e-25, beta=4.0)
    a = fit.fit_stiffness(data, profile=False, kh_star=ks)
    b = fit.fit_stiffness(data, profile=False, kh_star=ks, gradient="forward")
    np.testing.assert_allclose(b.value, a.value, rtol=1e-6)
    np.testing.assert_allclose(b.covariance, a.covariance, rtol=1e-8)
    with pytest.raises(ValueError, match="gradient = 'sideways' is invalid"):
        fit.fit_stiffness(data, kh_star=ks, gradient="sideways")


def test_a_fit_stopped_by_max_steps_has_a_result_code_or_raises():
    """One L-BFGS step is not enough: code 1 with throw=False (`converged` False), a
    RuntimeError naming the reason with throw=True (the same compiled solve)."""
    data, ks, _ = _problem(40, 1, 5e-26, 2e-25, beta=4.0)
    kw = dict(kh_star=ks, profile=False, max_steps=1)
    res = fit.fit_stiffness(data, throw=False, **kw)
    assert res.result == 1 and not res.converged and res.bootstrap_converged is None
    assert "max_steps" in fit.FIT_RESULTS[res.result]
    with pytest.raises(RuntimeError, match="max_steps"):
        fit.fit_stiffness(data, **kw)
