"""A calibration from start to end: the simulated design, coarse then fine, the surrogate fit,
the profile intervals, cross-validation, and a direct check of the surrogate at the fit.

1. **Coarse**: ``points`` Latin-hypercube design points over the bounds, every real grasp
   simulated ``trials`` times at each (common random numbers, :mod:`.design`); the surrogate
   and the fit (:mod:`.fit`).
2. **Fine**: ``refine_points`` more, in a box ``refine_width`` of each range either side of the
   coarse fit; the surrogate refitted on all points, and the fit again.
3. Profile likelihood of every fitted parameter (its 95% interval, or "not identified").
4. Leave-one-grasp-out and leave-one-object-out cross-validation.
5. **Check**: every grasp simulated ``check_trials`` times directly at the priors' medians and
   at the fit (fresh draws), beside the surrogate's prediction there.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import stats

from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.calibrate.design import CalibrationObject, SimSettings, run_design
from sawyer_grasp_env.calibrate.fit import (
    CrossValidation,
    Fit,
    FitConfig,
    Observations,
    Profile,
    Surrogate,
    cross_validate,
    fit_parameters,
    fit_surrogate,
    profile,
    surrogate_noise,
)
from sawyer_grasp_env.calibrate.params import ParameterSpace, SimParams


@dataclass(frozen=True)
class CalibrateConfig:
    """Everything a calibration run uses.

    Attributes
    ----------
    space : ParameterSpace
        The parameters fitted, their bounds and priors.
    fit : FitConfig
    settings : SimSettings
        The simulated attempts' shared settings (profile, lift or place, slot).
    points, refine_points : int
        Design points of the coarse and the fine stage.
    trials : int
        Simulated trials of every grasp at every design point.
    refine_width : float
        Half-width of the fine stage's box, as a fraction of each parameter's range.
    check_trials : int
        Direct simulated trials of every grasp at the priors' medians and at the fit.
    seed : int
        Seed of the design and of every calibration-error draw.
    """

    space: ParameterSpace = field(default_factory=ParameterSpace)
    fit: FitConfig = field(default_factory=FitConfig)
    settings: SimSettings = field(default_factory=SimSettings)
    points: int = 64
    refine_points: int = 32
    trials: int = 2
    refine_width: float = 0.2
    check_trials: int = 10
    seed: int = 0

    def __post_init__(self) -> None:
        if self.points < 8 or self.refine_points < 0 or self.trials < 1 or self.check_trials < 1:
            raise InputError(
                "calibrate needs points >= 8, refine_points >= 0, trials >= 1, check_trials >= 1"
            )
        if not 0 < self.refine_width <= 0.5:
            raise InputError(f"refine_width must be in (0, 0.5], got {self.refine_width!r}")

    @property
    def attempts_per_grasp(self) -> int:
        """Simulated attempts of each grasp in the whole run."""
        return (self.points + self.refine_points) * self.trials + 2 * self.check_trials


@dataclass(frozen=True)
class Calibration:
    """A run's results.

    Attributes
    ----------
    fit : Fit
    surrogate : Surrogate
    profiles : list of Profile
        One per fitted parameter, in the space's order.
    cross_validation : list of CrossValidation
        By grasp, and by object when there are two or more.
    checked_before, checked_after : (G,) float
        Directly simulated success of each grasp at the priors' medians and at the fit.
    predicted_after : (G,) float
        The surrogate's prediction at the fit.
    seconds : dict of str to float
        Wall time of the design, the fit, and the check.
    design : (m, d) float
        All design points.
    observations : Observations
        The real outcomes fitted.
    """

    fit: Fit
    surrogate: Surrogate
    profiles: list[Profile]
    cross_validation: list[CrossValidation]
    checked_before: np.ndarray
    checked_after: np.ndarray
    predicted_after: np.ndarray
    seconds: dict[str, float]
    design: np.ndarray
    observations: Observations

    def sim_params(self) -> SimParams:
        """The fitted values of the identified parameters, with their intervals."""
        values, intervals, unknown = {}, {}, []
        for j, prof in enumerate(self.profiles):
            if prof.identified:
                values[prof.name] = float(self.fit.theta[j])
                intervals[prof.name] = prof.interval
            else:
                unknown.append(prof.name)
        return SimParams(values, intervals, tuple(unknown))


def observations(objects: list[CalibrationObject]) -> Observations:
    """The real outcomes of every object's grasps, in order."""
    return Observations(
        np.concatenate([o.successes for o in objects]).astype(np.int64),
        np.concatenate([o.trials for o in objects]).astype(np.int64),
        np.concatenate([[o.name] * len(o.tips) for o in objects]),
    )


#: ``simulate(theta (m, d), trials, seed, first) -> (m, G, trials) bool``: every grasp
#: attempted at every design point (:func:`simulator_design`).
Simulate = Callable[[np.ndarray, int, int, int], np.ndarray]


def simulator_design(
    objects: list[CalibrationObject],
    config: CalibrateConfig,
    backend: Any,
    progress: Callable[[int], None] | None = None,
) -> Simulate:
    """The simulator as :func:`calibrate`'s ``simulate`` (:func:`.design.run_design`)."""

    def simulate(theta: np.ndarray, trials: int, seed: int, first: int) -> np.ndarray:
        return run_design(
            objects,
            config.space,
            theta,
            config.settings,
            trials,
            seed,
            backend,
            progress,
            first=first,
        )

    return simulate


def calibrate(
    obs: Observations,
    config: CalibrateConfig,
    simulate: Simulate,
    stage: Callable[[str], None] | None = None,
) -> Calibration:
    """Run a calibration of the real outcomes ``obs`` on the attempts of ``simulate`` (see
    the module notes); ``stage`` gets the name of each step as it starts."""
    say = stage or (lambda name: None)
    space, rng = config.space, np.random.default_rng(config.seed)
    t0 = time.perf_counter()

    say("coarse design")
    theta = space.unit_to_theta(
        stats.qmc.LatinHypercube(len(space.fit), seed=rng).random(config.points)
    )
    outcomes = simulate(theta, config.trials, config.seed, 0)
    coarse = fit_parameters(fit_surrogate(space, theta, outcomes, config.fit), obs, config.fit)
    if config.refine_points:
        say("fine design")
        fine = _refine_box(space, coarse.theta, config.refine_width, config.refine_points, rng)
        more = simulate(fine, config.trials, config.seed, len(theta))
        theta = np.vstack([theta, fine])
        outcomes = np.concatenate([outcomes, more])
    t1 = time.perf_counter()
    say("fit")
    surrogate = fit_surrogate(space, theta, outcomes, config.fit)
    fit = fit_parameters(surrogate, obs, config.fit, starts=coarse.theta[None])
    noise = [
        surrogate_noise(space, theta, outcomes, obs, j, config.fit, rng)
        for j in range(len(space.fit))
    ]
    profiles = [
        profile(surrogate, obs, fit, j, config.fit, noise[j]) for j in range(len(space.fit))
    ]
    folds = ["grasp"] + (["object"] if len(np.unique(obs.groups)) > 1 else [])
    cv = [cross_validate(surrogate, obs, config.fit, f) for f in folds]
    t2 = time.perf_counter()
    say("check")
    direct = simulate(np.vstack([space.centre, fit.theta]), config.check_trials, config.seed + 1, 0)
    t3 = time.perf_counter()
    return Calibration(
        fit,
        surrogate,
        profiles,
        cv,
        direct[0].mean(axis=1),
        direct[1].mean(axis=1),
        surrogate.probability(fit.theta),
        {"design": t1 - t0, "fit": t2 - t1, "check": t3 - t2},
        theta,
        obs,
    )


def _refine_box(
    space: ParameterSpace, centre: np.ndarray, width: float, n: int, rng: np.random.Generator
) -> np.ndarray:
    """``n`` Latin-hypercube points in the box ``width`` of each range either side of
    ``centre``, clipped to the bounds."""
    u0 = space.theta_to_unit(centre)
    lo, hi = np.clip(u0 - width, 0.0, 1.0), np.clip(u0 + width, 0.0, 1.0)
    u = lo + stats.qmc.LatinHypercube(len(u0), seed=rng).random(n) * (hi - lo)
    return space.unit_to_theta(u)
