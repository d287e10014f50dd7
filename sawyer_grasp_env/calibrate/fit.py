"""Maximum-likelihood fit of simulator parameters to real binary grasp outcomes, through a
surrogate of the simulated success probabilities.

The data: grasp ``g`` succeeded ``k_g`` times in ``n_g`` real trials. The model: the simulator at
parameters ``theta`` succeeds with probability ``p_g(theta)``; a trial's outcome is Bernoulli with
``q = eps + (1 - 2 eps) p_g(theta)`` (a lapse rate ``eps`` for what no simulator models: a
slipped tag detection, an operator's early call). The log-likelihood is

    l(theta) = sum_g k_g log q_g(theta) + (n_g - k_g) log(1 - q_g(theta)).

``p_g`` is not known in closed form: it is estimated from simulated attempts at design points
``theta_m`` with common random numbers (every grasp's trials draw their calibration errors from
one pool shared by all design points, :mod:`.design`). Per grasp, an additive logistic model,
piecewise linear and penalized in each parameter, smooths those outcomes into a surrogate
``p_g(theta)`` (:class:`Surrogate`).

The fit maximizes ``l(theta) + log prior(theta)`` (the priors are weak: a factor of 1.4-2 per
standard deviation) inside the bounds (:func:`fit_parameters`). Each parameter's 95% interval is
its profile likelihood's (:func:`profile`: ``l_max - l_profile(v) <= 1.92``, the other
parameters maximized, plus the surrogate's own noise, :func:`surrogate_noise`). A parameter
whose data-only profile stays within that of its best over the whole bounds is *not
identified*: no value in the bounds is rejected by the data, so none is reported.
Cross-validation (:func:`cross_validate`) refits without each grasp (or object) and scores the
held-out outcomes against the prediction before fitting (the priors' medians) and after.

Numpy and scipy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, special, stats

from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.calibrate.params import ParameterSpace

#: Chi-square(1) 95% quantile over two: the profile drop bounding an interval.
HALF_CHI2_95 = 0.5 * float(stats.chi2.ppf(0.95, 1))


@dataclass(frozen=True)
class FitConfig:
    """Numbers of the fit.

    Attributes
    ----------
    lapse : float
        Probability of an outcome no simulator models, each way (``eps``).
    knots : int
        Knots of each parameter's piecewise-linear term in the surrogate.
    smoothing : float
        Penalty on the second differences of those terms (larger: straighter).
    starts : int
        Local maximizations of the likelihood, started from the best design points.
    profile_points : int
        Grid points of each profile likelihood across the bounds.
    permutations : int
        Shuffled refits measuring the surrogate's own noise (:func:`surrogate_noise`).
    """

    lapse: float = 0.02
    knots: int = 8
    smoothing: float = 1.0
    starts: int = 5
    profile_points: int = 25
    permutations: int = 3

    def __post_init__(self) -> None:
        if not 0 <= self.lapse < 0.5:
            raise InputError(f"lapse must be in [0, 0.5), got {self.lapse!r}")
        if (
            self.knots < 3
            or not self.smoothing > 0
            or self.starts < 1
            or self.profile_points < 5
            or self.permutations < 0
        ):
            raise InputError(
                "knots must be >= 3, smoothing > 0, starts >= 1, profile_points >= 5 and "
                "permutations >= 0"
            )


@dataclass(frozen=True)
class Observations:
    """Real outcomes per grasp.

    Attributes
    ----------
    successes, trials : (g,) int
        Successful and judged trials of each grasp.
    groups : (g,) str
        Each grasp's object (the leave-one-object-out folds).
    """

    successes: np.ndarray
    trials: np.ndarray
    groups: np.ndarray

    def __post_init__(self) -> None:
        k, n = np.asarray(self.successes), np.asarray(self.trials)
        if k.shape != n.shape or k.ndim != 1 or len(k) != len(self.groups) or not len(k):
            raise InputError(
                "observations need one success count, trial count and object per grasp"
            )
        if np.any(n < 1) or np.any(k < 0) or np.any(k > n):
            raise InputError("each grasp needs 0 <= successes <= trials and trials >= 1")

    @property
    def rates(self) -> np.ndarray:
        """(g,) float: real success rate per grasp."""
        return np.asarray(self.successes / self.trials, dtype=np.float64)

    def take(self, idx: np.ndarray) -> Observations:
        """The grasps ``idx``."""
        return Observations(self.successes[idx], self.trials[idx], self.groups[idx])


@dataclass(frozen=True)
class Surrogate:
    """Per-grasp additive logistic models of simulated success over the parameters.

    ``logit p_g(theta) = a_g + sum_j f_gj(theta_j)``, each ``f_gj`` piecewise linear between
    ``knots`` equally spaced knots across the parameter's bounds (a P-spline of degree 1:
    Eilers and Marx, "Flexible smoothing with B-splines and penalties", Stat. Sci. 1996), its
    second differences penalized so it bends only where the simulated outcomes say so.

    Attributes
    ----------
    space : ParameterSpace
    coef : (g, f) float
        Coefficients per grasp over :meth:`features`' columns.
    knots : int
    cov : (g, f, f) float or None
        The coefficients' covariance (the inverse of the penalized fit's Hessian): how
        uncertain each grasp's surrogate is, from how many simulated outcomes it rests on.
    """

    space: ParameterSpace
    coef: np.ndarray
    knots: int
    cov: np.ndarray | None = None

    def features(self, theta: np.ndarray) -> np.ndarray:
        """(m, f) float: 1, then per parameter the hat functions of its knots but the first
        (f = 1 + d (knots - 1))."""
        u = self.space.theta_to_unit(np.atleast_2d(theta))
        grid = np.linspace(0.0, 1.0, self.knots)
        hats = np.clip(1.0 - np.abs(u[:, :, None] - grid) * (self.knots - 1), 0.0, None)
        return np.hstack([np.ones((len(u), 1)), hats[:, :, 1:].reshape(len(u), -1)])

    def probability(self, theta: np.ndarray) -> np.ndarray:
        """(m, g) float: simulated success probability of each grasp at each ``theta`` (m, d)
        (or (g,) for one ``theta`` (d,))."""
        z = self.features(theta) @ self.coef.T
        p = 1.0 / (1.0 + np.exp(-np.clip(z, -40, 40)))
        return np.asarray(p[0] if np.ndim(theta) == 1 else p)

    def moments(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(m, g) mean and variance of the simulated success probability at each ``theta``
        (m, d), from the coefficients' covariance (the logit's variance ``x' C x``, taken to
        the probability by the probit approximation of MacKay 1992 and the delta method)."""
        X = self.features(theta)
        z = X @ self.coef.T
        var_z = np.zeros_like(z) if self.cov is None else np.einsum("mf,gfh,mh->mg", X, self.cov, X)
        mean = 1.0 / (1.0 + np.exp(-np.clip(z / np.sqrt(1.0 + np.pi * var_z / 8.0), -40, 40)))
        return mean, (mean * (1.0 - mean)) ** 2 * var_z

    def take(self, idx: np.ndarray) -> Surrogate:
        """The surrogate of the grasps ``idx``."""
        cov = None if self.cov is None else self.cov[idx]
        return Surrogate(self.space, self.coef[idx], self.knots, cov)


def fit_surrogate(
    space: ParameterSpace, theta: np.ndarray, outcomes: np.ndarray, config: FitConfig
) -> Surrogate:
    """Fit the per-grasp surrogates.

    Parameters
    ----------
    theta : (m, d) float
        Design points, in the parameters' units.
    outcomes : (m, g, r) bool or int
        Simulated success of trial ``r`` of grasp ``g`` at design point ``m``.
    """
    theta = np.asarray(theta, dtype=np.float64)
    y = np.asarray(outcomes, dtype=np.float64)
    if y.ndim != 3 or len(y) != len(theta) or theta.shape[1:] != (len(space.fit),):
        raise InputError(
            f"design: expected theta (m, {len(space.fit)}) and outcomes (m, g, r), got "
            f"{theta.shape} and {y.shape}"
        )
    X = Surrogate(space, np.zeros((0, 1)), config.knots).features(theta)
    P = _penalty(len(space.fit), config.knots, config.smoothing)
    k, n = y.sum(axis=2), y.shape[2]  # (m, g) successes of n trials at each design point
    fits = [_logistic(X, k[:, g], n, P) for g in range(y.shape[1])]
    coef = np.array([w for w, _ in fits])
    cov = np.array([c for _, c in fits])
    return Surrogate(space, coef, config.knots, cov)


def _penalty(d: int, knots: int, smoothing: float) -> np.ndarray:
    """The P-spline penalty: ``smoothing`` times the squared second differences of each
    parameter's knot values (the first knot's value is 0), a tiny ridge to keep it definite."""
    D = np.diff(np.eye(knots), 2, axis=0)[:, 1:]
    block = smoothing * D.T @ D + 1e-4 * np.eye(knots - 1)
    P = np.zeros((1 + d * (knots - 1),) * 2)
    for j in range(d):
        s = 1 + j * (knots - 1)
        P[s : s + knots - 1, s : s + knots - 1] = block
    P[0, 0] = 1e-6  # the intercept is free
    return P


def _logistic(X: np.ndarray, k: np.ndarray, n: int, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Penalized binomial logistic regression by Newton's method: (f,) coefficients and their
    (f, f) covariance (the inverse Hessian at the optimum)."""
    w = np.zeros(X.shape[1])
    w[0] = np.log((k.sum() + 0.5) / (n * len(k) - k.sum() + 0.5))
    for _ in range(100):
        p = 1.0 / (1.0 + np.exp(-np.clip(X @ w, -40, 40)))
        grad = X.T @ (k - n * p) - P @ w
        H = (X * (n * p * (1 - p))[:, None]).T @ X + P
        step = np.linalg.solve(H, grad)
        w += step
        if np.abs(step).max() < 1e-9:
            break
    p = 1.0 / (1.0 + np.exp(-np.clip(X @ w, -40, 40)))
    H = (X * (n * p * (1 - p))[:, None]).T @ X + P
    return w, np.linalg.inv(H)


def log_likelihood(
    surrogate: Surrogate, obs: Observations, theta: np.ndarray, lapse: float
) -> np.ndarray:
    """(m,) float: the observations' log-likelihood at each ``theta`` (m, d), up to a constant
    (see the module notes).

    The surrogate's uncertainty enters it: grasp ``g``'s success probability is taken as a
    Beta variable with the surrogate's mean and variance (:meth:`Surrogate.moments`), so its
    outcomes are beta-binomial. A grasp whose surrogate rests on few informative simulated
    outcomes weighs less, and wiggles of a surrogate inside its own uncertainty cannot pass
    for information about a parameter. With no covariance it is the binomial likelihood."""
    mean, var = surrogate.moments(np.atleast_2d(theta))
    q = np.clip(lapse + (1 - 2 * lapse) * mean, 1e-9, 1 - 1e-9)
    v = (1 - 2 * lapse) ** 2 * var
    k, n = obs.successes, obs.trials
    binomial = k * np.log(q) + (n - k) * np.log1p(-q)
    concentration = q * (1 - q) / np.maximum(v, 1e-300) - 1.0
    tight = concentration > 1e6
    c = np.where(tight, 1e6, np.maximum(concentration, 1e-3))
    a, b = q * c, (1 - q) * c
    beta = special.betaln(k + a, n - k + b) - special.betaln(a, b)
    return np.asarray(np.where(tight, binomial, beta).sum(axis=1))


@dataclass(frozen=True)
class Fit:
    """The fitted parameters.

    Attributes
    ----------
    theta : (d,) float
        The maximum of the penalized likelihood.
    log_likelihood : float
        The data's log-likelihood there.
    """

    theta: np.ndarray
    log_likelihood: float


def fit_parameters(
    surrogate: Surrogate,
    obs: Observations,
    config: FitConfig,
    fixed: dict[int, float] | None = None,
    starts: np.ndarray | None = None,
    prior: bool = True,
    search: bool = True,
) -> Fit:
    """Maximize ``l(theta) + log prior(theta)`` inside the bounds (L-BFGS-B in scaled units),
    from ``config.starts`` starting points: the best of a grid of candidates.

    ``fixed`` holds parameters (by index) at a value (the profile likelihood); ``starts``
    (k, d) adds starting points; ``prior=False`` maximizes the likelihood alone;
    ``search=False`` starts from ``starts`` and the priors' medians only (no grid).
    """
    space = surrogate.space
    fixed = fixed or {}
    free = [j for j in range(len(space.fit)) if j not in fixed]

    def full(v: np.ndarray) -> np.ndarray:
        u = np.empty(len(space.fit))
        u[free] = v
        for j, value in fixed.items():
            u[j] = space.theta_to_unit(np.full(len(space.fit), value))[j]
        return space.unit_to_theta(u)

    def objective(v: np.ndarray) -> float:
        theta = full(v)
        value = float(log_likelihood(surrogate, obs, theta[None], config.lapse)[0])
        return -(value + (space.log_prior(theta) if prior else 0.0))

    candidates = _start_grid(len(free), starts, space, free, search)
    scores = [objective(c) for c in candidates]
    best_v, best = candidates[int(np.argmin(scores))], min(scores)
    for c in candidates[np.argsort(scores)[: config.starts]] if free else []:
        res = optimize.minimize(objective, c, method="L-BFGS-B", bounds=[(0.0, 1.0)] * len(free))
        if res.fun < best:
            best_v, best = res.x, float(res.fun)
    theta = full(np.asarray(best_v))
    return Fit(theta, float(log_likelihood(surrogate, obs, theta[None], config.lapse)[0]))


def _start_grid(
    d: int, starts: np.ndarray | None, space: ParameterSpace, free: list[int], search: bool
) -> np.ndarray:
    """Starting points in the free parameters' unit cube: a fixed Sobol set of 64 (seeded: the
    fit is deterministic) when ``search``, the priors' medians, and ``starts``."""
    if d == 0:
        return np.zeros((1, 0))
    sobol = stats.qmc.Sobol(d, scramble=True, seed=np.random.default_rng(0))
    grid = sobol.random(64) if search else np.zeros((0, d))
    centre = space.theta_to_unit(space.centre)[free][None]
    extra = [] if starts is None else [space.theta_to_unit(np.atleast_2d(starts))[:, free]]
    return np.asarray(np.clip(np.vstack([grid, centre, *extra]), 0.0, 1.0))


@dataclass(frozen=True)
class Profile:
    """One parameter's profile likelihood.

    Attributes
    ----------
    name : str
    values : (k,) float
        Grid across the bounds (and the fit).
    penalized : (k,) float
        Maximum of ``l + log prior`` with the parameter held at each value.
    data_only : (k,) float
        Maximum of ``l`` alone likewise.
    interval : (float, float)
        Where ``penalized`` is within 1.92 of its best (the grid's end when it never drops).
    identified : bool
        Whether ``data_only`` drops more than the threshold anywhere within the bounds, and the
        interval is not the whole bounds.
    """

    name: str
    values: np.ndarray
    penalized: np.ndarray
    data_only: np.ndarray
    interval: tuple[float, float]
    identified: bool


def profile(
    surrogate: Surrogate,
    obs: Observations,
    fit: Fit,
    j: int,
    config: FitConfig,
    noise: float = 0.0,
) -> Profile:
    """The profile likelihood of parameter ``j`` (see :class:`Profile`); ``noise`` (from
    :func:`surrogate_noise`) is added to the 1.92 threshold of the interval and of the
    identification."""
    space = surrogate.space
    p = space.varied[j]
    values = np.unique(
        np.append(np.linspace(p.lower, p.upper, config.profile_points), fit.theta[j])
    )
    pen: list[float] = []
    data: list[float] = []
    for v in values:
        warm = fit.theta.copy()
        warm[j] = v
        for prior, out in ((True, pen), (False, data)):
            f = fit_parameters(surrogate, obs, config, {j: float(v)}, warm[None], prior, False)
            out.append(f.log_likelihood + (space.log_prior(f.theta) if prior else 0.0))
    pen_a, data_a = np.array(pen), np.array(data)
    lo, hi = _crossings(values, pen_a - (pen_a.max() - HALF_CHI2_95 - noise))
    whole = lo <= p.lower and hi >= p.upper
    identified = bool(data_a.max() - data_a.min() > HALF_CHI2_95 + noise) and not whole
    return Profile(p.name, values, pen_a, data_a, (lo, hi), identified)


def _crossings(values: np.ndarray, above: np.ndarray) -> tuple[float, float]:
    """Where ``above`` (a profile minus its threshold, over the sorted grid ``values``) crosses
    zero either side of its best point, linearly interpolated; the grid's end where it does
    not."""
    best = int(np.argmax(above))
    ends = []
    for step in (-1, 1):
        i = best
        while 0 <= i + step < len(values) and above[i + step] >= 0:
            i += step
        j = i + step
        if 0 <= j < len(values):  # crossing between i (inside) and j (outside)
            t = above[i] / (above[i] - above[j])
            ends.append(float(values[i] + t * (values[j] - values[i])))
        else:
            ends.append(float(values[i]))
    return ends[0], ends[1]


def surrogate_noise(
    space: ParameterSpace,
    theta: np.ndarray,
    outcomes: np.ndarray,
    obs: Observations,
    j: int,
    config: FitConfig,
    rng: np.random.Generator,
) -> float:
    """How far parameter ``j``'s data-only profile drops from the surrogate's own noise: the
    largest drop over ``config.permutations`` refits with ``j``'s design values shuffled
    (which breaks any effect it has, keeping the outcomes' noise). A profile must drop by more
    than 1.92 plus this to identify the parameter, and intervals widen by it.

    Without it, a surrogate fitted to a few hundred simulated outcomes per grasp bends a little
    along every parameter, and those bends, summed over grasps, read as information about a
    parameter the simulator ignores."""
    drops = []
    for _ in range(config.permutations):
        shuffled = np.array(theta, dtype=np.float64)
        shuffled[:, j] = rng.permutation(shuffled[:, j])
        surrogate = fit_surrogate(space, shuffled, outcomes, config)
        fit = fit_parameters(surrogate, obs, config, prior=False)
        prof = profile(surrogate, obs, fit, j, config)
        drops.append(float(prof.data_only.max() - prof.data_only.min()))
    return max(drops, default=0.0)


@dataclass(frozen=True)
class Scores:
    """How well predicted success matches real outcomes.

    Attributes
    ----------
    log_likelihood : float
        Of the real outcomes under the predictions (with the lapse), per trial.
    brier : float
        Mean squared difference of prediction and outcome, per trial.
    spearman : float
        Rank correlation of predicted and real success rate across grasps (nan if constant).
    mae : float
        Mean absolute difference of predicted and real success rate across grasps.
    """

    log_likelihood: float
    brier: float
    spearman: float
    mae: float


def score_predictions(p: np.ndarray, obs: Observations, lapse: float) -> Scores:
    """:class:`Scores` of predicted success ``p`` (g,) against the observations."""
    p = np.asarray(p, dtype=np.float64)
    k, n = obs.successes, obs.trials
    q = np.clip(lapse + (1 - 2 * lapse) * p, 1e-12, 1 - 1e-12)
    ll = float((k * np.log(q) + (n - k) * np.log1p(-q)).sum() / n.sum())
    brier = float((k * (1 - p) ** 2 + (n - k) * p**2).sum() / n.sum())
    rates = obs.rates
    constant = np.ptp(p) < 1e-12 or np.ptp(rates) < 1e-12
    rho = float("nan") if constant else float(stats.spearmanr(p, rates).statistic)
    return Scores(ll, brier, rho, float(np.abs(p - rates).mean()))


@dataclass(frozen=True)
class CrossValidation:
    """Held-out predictions before and after fitting.

    Attributes
    ----------
    folds : str
        ``"grasp"`` (leave one grasp out) or ``"object"``.
    before, after : Scores
        Of the held-out predictions at the priors' medians and at each fold's fit.
    predicted_before, predicted_after : (g,) float
        The held-out predicted success of every grasp.
    """

    folds: str
    before: Scores
    after: Scores
    predicted_before: np.ndarray
    predicted_after: np.ndarray


def cross_validate(
    surrogate: Surrogate, obs: Observations, config: FitConfig, folds: str
) -> CrossValidation:
    """Leave-one-grasp-out (``folds="grasp"``) or leave-one-object-out (``"object"``)."""
    if folds not in ("grasp", "object"):
        raise InputError(f"folds must be grasp or object, got {folds!r}")
    keys = np.arange(len(obs.trials)) if folds == "grasp" else obs.groups
    before = surrogate.probability(surrogate.space.centre)
    after = np.empty(len(obs.trials))
    for key in np.unique(keys):
        held = keys == key
        if held.all():
            raise InputError(f"leave-one-{folds}-out needs data from at least two {folds}s")
        rest = np.flatnonzero(~held)
        fold = fit_parameters(surrogate.take(rest), obs.take(rest), config)
        after[held] = surrogate.probability(fold.theta)[held]
    return CrossValidation(
        folds,
        score_predictions(before, obs, config.lapse),
        score_predictions(after, obs, config.lapse),
        before,
        after,
    )
