"""The calibration's fit on a known success model: the truth is recovered inside the reported
intervals, a parameter with no effect is reported as not identified, held-out predictions
improve on the defaults, and bad observations are refused.

The stand-in for the simulator is a closed-form success probability with the simulator's own
sensitivities (a friction threshold per grasp, a tolerance of calibration error per grasp); its
outcomes are Bernoulli draws with the design's common random numbers (every grasp's pool of
draws, :func:`sawyer_grasp_env.calibrate.design.pool_indices`), as the simulated design has
them."""

from __future__ import annotations

import numpy as np
import pytest

from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.calibrate.design import pool_indices
from sawyer_grasp_env.calibrate.fit import (
    FitConfig,
    Observations,
    cross_validate,
    fit_surrogate,
    log_likelihood,
    score_predictions,
)
from sawyer_grasp_env.calibrate.params import ParameterSpace
from sawyer_grasp_env.calibrate.run import CalibrateConfig, Calibration, calibrate

SPACE = ParameterSpace(fit=("friction", "pose_noise", "grip_force"))
TRUTH = np.array([0.35, 0.008, 20.0])
GRASPS, TRIALS, POOL = 30, 10, 128


class Model:
    """Grasp ``g`` holds when friction exceeds its threshold ``c_g`` (a logistic edge 0.08
    wide) and keeps hold of a calibration error of spread ``sigma`` with probability
    ``exp(-(sigma / s_g)^2)``; the grip force does not matter."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.c = rng.uniform(0.2, 0.6, GRASPS)
        self.s = rng.uniform(0.006, 0.02, GRASPS)

    def p(self, theta: np.ndarray) -> np.ndarray:
        theta = np.atleast_2d(theta)
        hold = 1.0 / (1.0 + np.exp(-(theta[:, :1] - self.c) / 0.08))
        return np.asarray(hold * np.exp(-((theta[:, 1:2] / self.s) ** 2)))

    def simulate(self, theta: np.ndarray, trials: int, seed: int, first: int) -> np.ndarray:
        """(m, G, trials) bool: the design's outcomes, drawn as the simulated design draws."""
        pool = np.random.default_rng(seed).random((GRASPS, POOL))
        u = np.stack([pool[:, pool_indices(first + m, trials, POOL)] for m in range(len(theta))])
        return np.asarray(u < self.p(theta)[:, :, None])


@pytest.fixture(scope="module")
def run() -> tuple[Model, Observations, Calibration]:
    rng = np.random.default_rng(5)
    model = Model(rng)
    k = rng.binomial(TRIALS, model.p(TRUTH)[0])
    obs = Observations(k, np.full(GRASPS, TRIALS), np.repeat(["a", "b", "c"], GRASPS // 3))
    fit = FitConfig(profile_points=13, permutations=2)
    config = CalibrateConfig(space=SPACE, fit=fit, check_trials=20)
    return model, obs, calibrate(obs, config, model.simulate)


def test_the_truth_is_inside_the_intervals_and_the_unused_parameter_is_not_identified(
    run: tuple[Model, Observations, Calibration],
) -> None:
    _, _, result = run
    friction, noise, force = result.profiles
    assert friction.identified and noise.identified and not force.identified
    for j, prof in enumerate((friction, noise)):
        lo, hi = prof.interval
        assert lo <= TRUTH[j] <= hi, (prof.name, prof.interval)
        assert lo <= result.fit.theta[j] <= hi
        p = SPACE.varied[j]
        assert hi - lo < 0.6 * (p.upper - p.lower)  # informative, not the whole bounds
    params = result.sim_params()
    assert set(params.values) == {"friction", "pose_noise"}
    assert params.not_identified == ("grip_force",)
    assert params.intervals["pose_noise"] == noise.interval


def test_the_fit_is_the_likelihoods_maximum(run: tuple[Model, Observations, Calibration]) -> None:
    """No point of a dense random sample of the bounds has a higher penalized likelihood."""
    _, obs, result = run
    best = result.fit.log_likelihood + SPACE.log_prior(result.fit.theta)
    sample = SPACE.unit_to_theta(np.random.default_rng(1).random((4000, 3)))
    others = log_likelihood(result.surrogate, obs, sample, FitConfig().lapse)
    others = others + np.array([SPACE.log_prior(t) for t in sample])
    assert others.max() <= best + 1e-6


def test_the_surrogate_follows_the_model(run: tuple[Model, Observations, Calibration]) -> None:
    """Near the fit, where the fine stage put its points, and at the direct check."""
    model, _, result = run
    rng = np.random.default_rng(2)
    u = np.clip(SPACE.theta_to_unit(result.fit.theta) + rng.uniform(-0.1, 0.1, (300, 3)), 0, 1)
    theta = SPACE.unit_to_theta(u)
    err = np.abs(result.surrogate.probability(theta) - model.p(theta))
    assert float(np.median(err)) < 0.08
    assert float(np.abs(result.predicted_after - result.checked_after).mean()) < 0.12


def test_held_out_predictions_improve_on_the_defaults(
    run: tuple[Model, Observations, Calibration],
) -> None:
    """The defaults (friction 0.5, 3 mm) are off the truth: held-out predictions after the fit
    beat those before it on log-likelihood and Brier score, by grasp and by object."""
    _, obs, result = run
    assert [cv.folds for cv in result.cross_validation] == ["grasp", "object"]
    for cv in result.cross_validation:
        assert cv.after.log_likelihood > cv.before.log_likelihood
        assert cv.after.brier < cv.before.brier
    with pytest.raises(InputError, match="folds must be grasp or object"):
        cross_validate(result.surrogate, obs, FitConfig(), "trial")


def test_the_scores_of_predictions() -> None:
    """Hand-computed: two grasps, 1 of 2 and 2 of 2 successes, predicted 0.5 and 1."""
    obs = Observations(np.array([1, 2]), np.array([2, 2]), np.array(["a", "a"]))
    s = score_predictions(np.array([0.5, 1.0]), obs, lapse=0.0)
    assert s.brier == pytest.approx((0.25 + 0.25 + 0 + 0) / 4)
    assert s.mae == pytest.approx(0.0)
    assert s.log_likelihood == pytest.approx(2 * np.log(0.5) / 4)
    assert s.spearman == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("k", "n", "said"),
    [
        ([3], [2], "0 <= successes <= trials"),
        ([0], [0], "trials >= 1"),
        ([1, 2], [3], "one success count"),
    ],
)
def test_bad_observations_are_refused(k: list[int], n: list[int], said: str) -> None:
    with pytest.raises(InputError, match=said):
        Observations(np.array(k), np.array(n), np.array(["a"] * len(k)))


def test_a_design_of_the_wrong_shape_is_refused() -> None:
    with pytest.raises(InputError, match=r"expected theta \(m, 3\) and outcomes \(m, g, r\)"):
        fit_surrogate(SPACE, np.zeros((4, 2)), np.zeros((4, 2, 1)), FitConfig())


def test_the_likelihood_is_binomial_with_the_lapse_and_beta_binomial_with_uncertainty() -> None:
    """Against scipy: a surrogate of known logit (one grasp, one parameter), without a
    covariance the binomial log-pmf of q = eps + (1 - 2 eps) p, with one the beta-binomial of
    the surrogate's mean and variance (both without the constant binomial coefficient)."""
    from scipy import special, stats

    from sawyer_grasp_env.calibrate.fit import Surrogate

    space = ParameterSpace(fit=("friction",))
    coef = np.zeros((1, 1 + 7))
    coef[0, 0] = 0.4  # logit 0.4 everywhere
    obs = Observations(np.array([3]), np.array([5]), np.array(["a"]))
    theta = np.array([[0.5]])
    exact = Surrogate(space, coef, 8)
    q = 0.02 + 0.96 / (1 + np.exp(-0.4))
    log_c = np.log(special.comb(5, 3))
    expected = stats.binom.logpmf(3, 5, q) - log_c
    assert log_likelihood(exact, obs, theta, 0.02)[0] == pytest.approx(expected, rel=1e-9)
    cov = np.zeros((1, 8, 8))
    cov[0, 0, 0] = 0.5  # the logit's variance
    unsure = Surrogate(space, coef, 8, cov)
    mean, var = unsure.moments(theta)
    qm, qv = 0.02 + 0.96 * mean[0, 0], 0.96**2 * var[0, 0]
    c = qm * (1 - qm) / qv - 1
    expected = stats.betabinom.logpmf(3, 5, qm * c, (1 - qm) * c) - log_c
    assert log_likelihood(unsure, obs, theta, 0.02)[0] == pytest.approx(expected, rel=1e-9)
    assert mean[0, 0] < 1 / (1 + np.exp(-0.4))  # uncertainty pulls the mean towards 1/2
