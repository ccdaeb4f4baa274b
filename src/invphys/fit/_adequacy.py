"""Model adequacy: do the whitened residuals of a best fit look like the noise model says?

A fit's intervals are conditional on its model. These tests ask whether the data contradict
the model, on the *whitened* residuals of each sensor (for AR(1) errors the Prais–Winsten
innovations :math:`(e_t - \\rho e_{t-1})/(\\sigma\\sqrt{1-\\rho^2})`, for white errors
:math:`e_t/\\sigma`), which are independent standard normal when the model is right:

- **Ljung–Box** [1]_ at ``lags = min(20, n // 5)``:
  :math:`Q = n(n+2)\\sum_{k=1}^{L} \\hat r_k^2/(n-k)`, χ² with ``lags − m`` degrees of
  freedom, ``m`` the noise model's correlation parameters (1 for AR(1), 0 for white);
  the autocorrelations :math:`\\hat r_k` of the demeaned series, valid samples only (the
  samples of all segments joined), as :func:`statsmodels.stats.diagnostic.acorr_ljungbox`
  computes them.
- **Runs test** (Wald–Wolfowitz [2]_) on the signs of the whitened residuals: too few runs
  of one sign means a structured, slow misfit; the normal approximation
  :math:`z = (R - \\mu_R)/\\sigma_R`, :math:`\\mu_R = 2n_+n_-/n + 1`,
  :math:`\\sigma_R^2 = 2n_+n_-(2n_+n_- - n)/(n^2(n-1))`, two-sided.
- **Cumulative periodogram** (Bartlett's test, Durbin's form [4]_): the Kolmogorov–Smirnov
  distance of the normalised cumulative periodogram from the uniform that white noise
  gives, exact p-value; it sees power left at low frequencies (a slow misfit the AR(1)
  model only partly absorbed), which the 20 lags of Ljung–Box dilute.
- **Offset variant**: each sensor's calibration offset freed with a Gaussian prior (mean 0
  about the configured offset, sd = the instrument's stated accuracy) and the fit repeated
  from the best fit; the likelihood-ratio statistic :math:`2\\Delta\\log L` is referred to
  χ² with one degree of freedom per offset. A gain of more than 2 in log L (p ≈ 0.046 for
  one offset) is what a constant misfit looks like.

The p-values of all sensors' tests are Holm-adjusted [3]_ together (family-wise α = 0.05).
Besides the tests, a **slow misfit** is flagged when a sensor's AR(1) correlation time
:math:`\\tau = -\\Delta t/\\ln\\rho` exceeds one hour or 10 % of the window: sensor noise
decorrelates in minutes, a model that misses the physics leaves errors that persist for
hours, which the AR(1) model then absorbs. The model is *adequate* when no adjusted p-value
is below α and no sensor has a slow misfit.

Nothing here reads, writes or prints.

References
----------
.. [1] G. M. Ljung and G. E. P. Box, "On a measure of lack of fit in time series models,"
   *Biometrika* 65(2), 297–303, 1978.
.. [2] A. Wald and J. Wolfowitz, "On a test whether two samples are from the same
   population," *Ann. Math. Statist.* 11(2), 147–162, 1940.
.. [3] S. Holm, "A simple sequentially rejective multiple test procedure," *Scand. J.
   Statist.* 6(2), 65–70, 1979.
.. [4] J. Durbin, "Tests for serial correlation in regression analysis based on the
   periodogram of least-squares residuals," *Biometrika* 56(1), 1–15, 1969.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import jax
import jax.numpy as jnp
import numpy as np
from scipy import stats

from ._noise import ar1_whiten, estimate_ar1
from ._problem import Problem, ProblemFit

__all__ = [
    "ALPHA",
    "Adequacy",
    "AdequacyTest",
    "OffsetVariant",
    "SensorResiduals",
    "adequacy_verdict",
    "correlation_time",
    "cumulative_periodogram",
    "holm",
    "ljung_box",
    "model_adequacy",
    "offset_step",
    "offset_variant",
    "raw_residuals",
    "runs_test",
    "unit_offset_rows",
    "whitened_residuals",
]

ALPHA = 0.05
"""Family-wise significance level of the Holm-adjusted tests."""
SLOW_SECONDS = 3600.0
"""A correlation time above this (or above 10 % of the window) is a slow misfit. [s]"""
SLOW_FRACTION = 0.1
"""… or above this fraction of the window."""
OFFSET_GAIN = 2.0
"""A log-likelihood gain of the offset variant above this is a constant misfit."""


def ljung_box(x, lags: int, model_df: int = 0) -> tuple[float, float, int]:
    """Ljung–Box statistic of a series (module docstring).

    Parameters
    ----------
    x
        The series, shape ``(n,)`` (demeaned here). [any]
    lags
        Number of autocorrelation lags summed, ``L``.
    model_df
        Parameters of the fitted correlation model (subtracted from the degrees of freedom).

    Returns
    -------
    ``(Q, p_value, df)`` with ``df = lags − model_df`` (≥ 1).

    Examples
    --------
    >>> import numpy as np
    >>> q, p, df = ljung_box(np.random.default_rng(0).normal(size=500), 10)
    >>> df, bool(p > 0.05)
    (10, True)
    """
    d = np.asarray(x, dtype=float)
    d = d - d.mean()
    n = d.size
    if lags < 1 or lags >= n:
        raise ValueError(f"ljung_box: lags must be in [1, {n - 1}]; got {lags}")
    df = lags - int(model_df)
    if df < 1:
        raise ValueError(f"ljung_box: lags − model_df must be ≥ 1; got {lags} − {model_df}")
    denom = float(np.dot(d, d))
    k = np.arange(1, lags + 1)
    r = np.array([np.dot(d[j:], d[:-j]) for j in k]) / denom
    q = float(n * (n + 2) * np.sum(r**2 / (n - k)))
    return q, float(stats.chi2.sf(q, df)), df


def runs_test(x, cutoff: float = 0.0) -> tuple[float, float, int]:
    """Wald–Wolfowitz runs test on the signs of ``x − cutoff`` (normal approximation).

    Values ``≥ cutoff`` count as one sign, the rest as the other (as statsmodels'
    ``runstest_1samp``); no continuity correction.

    Parameters
    ----------
    x
        The series, shape ``(n,)``.
    cutoff
        The level the signs are taken about.

    Returns
    -------
    ``(z, p_value, runs)``: z < 0 means fewer runs than chance (a slow, structured
    misfit); two-sided p; the number of runs. ``(nan, 1.0, runs)`` when every value has
    the same sign.

    Examples
    --------
    >>> z, p, runs = runs_test([1.0, 2.0, -1.0, -3.0, 0.5, -0.2])
    >>> runs, round(z, 6)
    (4, 0.0)
    """
    s = np.asarray(x, dtype=float) >= cutoff
    n = s.size
    n1 = int(s.sum())
    n2 = n - n1
    runs = int(1 + np.count_nonzero(s[1:] != s[:-1])) if n else 0
    if n1 == 0 or n2 == 0:
        return math.nan, 1.0, runs
    mu = 2.0 * n1 * n2 / n + 1.0
    var = 2.0 * n1 * n2 * (2.0 * n1 * n2 - n) / (n * n * (n - 1.0))
    z = (runs - mu) / math.sqrt(var)
    return float(z), float(2.0 * stats.norm.sf(abs(z))), runs


def cumulative_periodogram(x) -> tuple[float, float, int]:
    """Bartlett's cumulative-periodogram test of whiteness (Durbin's form [4]_).

    For white noise the normalised cumulative periodogram
    :math:`C_k = \\sum_{j \\le k} I(f_j) / \\sum_{j \\le m} I(f_j)`, ``k = 1 … m − 1`` at the
    Fourier frequencies ``f_j = j/n`` (``m = ⌊(n − 1)/2⌋``), is distributed as the order
    statistics of ``m − 1`` uniform variates; the statistic is their Kolmogorov–Smirnov
    distance from the uniform, with its exact p-value (:func:`scipy.stats.kstest`). Power
    left at low frequencies — a slow misfit that an AR(1) model only partly absorbed —
    makes ``C_k`` rise early.

    Parameters
    ----------
    x
        The series, shape ``(n,)`` (demeaned here), ``n ≥ 7``.

    Returns
    -------
    ``(D, p_value, m − 1)``.

    Examples
    --------
    >>> import numpy as np
    >>> d, p, k = cumulative_periodogram(np.random.default_rng(0).normal(size=501))
    >>> k, bool(p > 0.05)
    (249, True)
    """
    d = np.asarray(x, dtype=float)
    d = d - d.mean()
    n = d.size
    m = (n - 1) // 2
    if m < 3:
        raise ValueError(f"cumulative_periodogram: needs at least 7 samples; got {n}")
    power = np.abs(np.fft.rfft(d)[1 : m + 1]) ** 2
    c = np.cumsum(power) / power.sum()
    res = stats.kstest(c[:-1], "uniform")
    return float(res.statistic), float(res.pvalue), m - 1


def holm(p_values) -> np.ndarray:
    """Holm's step-down adjusted p-values (monotone, capped at 1).

    Examples
    --------
    >>> holm([0.01, 0.04, 0.03]).round(3).tolist()
    [0.03, 0.06, 0.06]
    """
    p = np.asarray(p_values, dtype=float)
    m = p.size
    order = np.argsort(p)
    adj = np.minimum(1.0, np.maximum.accumulate((m - np.arange(m)) * p[order]))
    out = np.empty(m)
    out[order] = adj
    return out


def correlation_time(rho: float, dt: float) -> float:
    """AR(1) correlation time ``−Δt / ln ρ`` (0 for ρ ≤ 0, ``inf`` for ρ ≥ 1). [s]

    Examples
    --------
    >>> round(correlation_time(0.5, 60.0), 2)
    86.56
    """
    if rho <= 0:
        return 0.0
    if rho >= 1:
        return math.inf
    return -dt / math.log(rho)


def raw_residuals(problem: Problem, values: Mapping[str, float]) -> dict[str, np.ndarray]:
    """Each sensor's observed − predicted at ``values`` (zero where masked), compiled once."""
    raw = jax.jit(problem.raw_residuals)({k: jnp.asarray(v) for k, v in values.items()})
    return {k: np.asarray(v) for k, v in raw.items()}


def whitened_residuals(
    problem: Problem, values: Mapping[str, float], raw: Mapping[str, np.ndarray] | None = None
) -> dict[str, np.ndarray]:
    """Each sensor's whitened residuals at ``values`` (valid samples only). [-]

    ``values`` must hold ``sigma_<sensor>`` (and ``rho_<sensor>`` for AR(1) sensors), as
    :attr:`ProblemFit.values` does; ``raw`` (:func:`raw_residuals` at ``values``) saves
    computing them again.
    """
    raw = raw_residuals(problem, values) if raw is None else raw
    out = {}
    for o in problem.observations:
        m = np.asarray(o.mask)
        e = np.asarray(raw[o.name])
        sigma = float(values[f"sigma_{o.name}"])
        if o.noise == "ar1":
            starts = problem._starts[o.name]
            w = np.asarray(ar1_whiten(e, sigma, float(values[f"rho_{o.name}"]), m, starts))
        else:
            w = e / sigma
        out[o.name] = w[m]
    return out


@dataclasses.dataclass(frozen=True)
class OffsetVariant:
    """The best fit repeated with each sensor's calibration offset free.

    Attributes
    ----------
    offsets, offset_stderr
        Fitted offset (relative to the configured one) and its Laplace standard error, by
        sensor. [the sensor's unit]
    prior_sd
        The Gaussian prior's sd by sensor (the stated accuracy). [the sensor's unit]
    values, stderr
        Best-fit values and standard errors of the physical parameters in the variant.
    delta_log_likelihood
        Log-likelihood gain over the best fit (noise scales held). [-]
    p_value
        ``χ²_k`` survival function of ``2 Δ log L``, ``k`` offsets.
    """

    offsets: Mapping[str, float]
    offset_stderr: Mapping[str, float]
    prior_sd: Mapping[str, float]
    values: Mapping[str, float]
    stderr: Mapping[str, float]
    delta_log_likelihood: float
    p_value: float


def offset_variant(
    pf: ProblemFit,
    offset_sd: Mapping[str, float],
    raw: Mapping[str, np.ndarray] | None = None,
) -> OffsetVariant:
    """``pf`` with a free additive offset on the named sensors: one Gauss–Newton step.

    The offsets ``c`` (Gaussian priors, mean 0 about the configured offset, sd ``s``
    = ``offset_sd``) join the physical parameters. From the best fit, where the gradient
    with respect to the physical parameters vanishes, the step ``(δ, c)`` solves the
    augmented normal equations ``Jᵀ J δ − Jᵀ A c = 0`` and
    ``−Aᵀ J δ + (Aᵀ A + S⁻²) c = Aᵀ r``, with ``J`` the whitened Jacobian of the best fit
    (prior rows included), ``r`` its whitened residuals and ``A`` each sensor's whitened
    unit offset (``1 − ρ`` inside a segment, ``√(1 − ρ²)`` at a segment start, over the
    sensor's residual scale), ``S = diag(s)``. The log-likelihood gain at fixed noise
    scales is then ``½ cᵀ Aᵀ r + ½ cᵀ S⁻² c``. For a model linear in its parameters the
    step is the refit; near the optimum of a nonlinear one it is the refit's first
    Gauss–Newton iterate, and it costs no model evaluation.

    Parameters
    ----------
    pf
        The best fit (:func:`~invphys.fit.fit_problem`).
    offset_sd
        Sensor name → the prior sd of its offset (the instrument's stated accuracy), in the
        sensor's unit; sensors not named keep their offset.
    raw
        The raw residuals at the best fit (:func:`raw_residuals`), if already computed.

    Returns
    -------
    :class:`OffsetVariant`.
    """
    problem, res = pf.problem, pf.result
    names = [o.name for o in problem.observations if o.name in offset_sd]
    if not names:
        raise ValueError("offset_variant: no sensor of the problem is named in offset_sd")
    raw = raw_residuals(problem, pf.values) if raw is None else raw
    r, a = _whitened_rows(problem, res, raw, names)
    jac = np.nan_to_num(np.asarray(res.jacobian, dtype=float))
    p = jac.shape[1]
    delta, c, gain, h_inv = offset_step(jac, r, a, [float(offset_sd[n]) for n in names])
    redchi = float(res.redchi) if math.isfinite(res.redchi) and res.covariance_scaled else 1.0
    sd = np.sqrt(np.clip(np.diag(h_inv), 0.0, None) * redchi)
    values = {k: float(res.values[k]) for k in problem.physical_params}
    stderr = {k: float(res.stderr[k]) for k in problem.physical_params}
    for j, k in enumerate(res.free):
        if k in values:
            values[k] += float(delta[j])
            stderr[k] = float(sd[j])
    return OffsetVariant(
        offsets={n: float(c[i]) for i, n in enumerate(names)},
        offset_stderr={n: float(sd[p + i]) for i, n in enumerate(names)},
        prior_sd={n: float(offset_sd[n]) for n in names},
        values=values,
        stderr=stderr,
        delta_log_likelihood=float(gain),
        p_value=float(stats.chi2.sf(max(2.0 * gain, 0.0), len(names))),
    )


def offset_step(jac, r, a, prior_sd) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """The offset variant's Gauss–Newton step from a best fit (:func:`offset_variant`).

    Parameters
    ----------
    jac
        ``(m, p)`` whitened Jacobian of the best fit's residual rows (prior rows after the
        data rows), in any parametrisation of the ``p`` parameters.
    r
        ``(n,)`` whitened data rows, ``n ≤ m`` (the first ``n`` rows of ``jac``).
    a
        ``(n, k)`` each offset's whitened unit column (:func:`unit_offset_rows`).
    prior_sd
        ``(k,)`` prior sd of each offset. [the sensor's unit]

    Returns
    -------
    ``(delta, c, gain, h_inv)``: the parameters' step, the offsets, the log-likelihood gain
    ``½ cᵀ Aᵀ r + ½ cᵀ S⁻² c`` and the inverse of the augmented normal matrix (offsets
    last).
    """
    jac = np.asarray(jac, dtype=float)
    r = np.asarray(r, dtype=float)
    a = np.asarray(a, dtype=float).reshape(r.shape[0], -1)
    p = jac.shape[1]
    a_full = np.zeros((jac.shape[0], a.shape[1]))
    a_full[: a.shape[0]] = a
    prec = np.diag(1.0 / np.asarray(prior_sd, dtype=float) ** 2)
    h = np.block([[jac.T @ jac, -jac.T @ a_full], [-a_full.T @ jac, a_full.T @ a_full + prec]])
    g = np.concatenate([np.zeros(p), a.T @ r])
    h_inv = np.linalg.pinv(h, rcond=1e-12)
    step = h_inv @ g
    delta, c = step[:p], step[p:]
    gain = 0.5 * float(c @ (a.T @ r)) + 0.5 * float(c @ prec @ c)
    return delta, c, gain, h_inv


def unit_offset_rows(rho: float, starts, scale: float) -> np.ndarray:
    """A unit offset's whitened rows: ``1 − ρ`` inside a segment, ``√(1 − ρ²)`` at a
    segment start, over the residual scale (``ρ = 0``: white errors). [1/the unit]"""
    s = np.asarray(starts, dtype=bool)
    return np.where(s, math.sqrt(1.0 - rho * rho), 1.0 - rho) / scale


def _whitened_rows(problem: Problem, res, raw: Mapping[str, np.ndarray], names):
    """The least-squares residual rows of the best fit (as :meth:`Problem.residuals` makes
    them, with the ρ the fit held) and each named sensor's whitened unit offset."""
    r_parts, a_cols = [], []
    for o in problem.observations:
        m = np.asarray(o.mask)
        e, scale = raw[o.name], problem.scales[o.name]
        starts = problem._starts[o.name]
        if o.noise == "ar1":
            rho = float(res.values[f"rho_{o.name}"])
            e_prev = np.concatenate([[0.0], e[:-1]])
            w = np.where(starts, math.sqrt(1 - rho * rho) * e, e - rho * e_prev)
            unit = unit_offset_rows(rho, starts, scale)
        else:
            w, unit = e, np.full(e.shape, 1.0 / scale)
        r_parts.append(w[m] / scale)
        col = np.zeros((int(m.sum()), len(names)))
        if o.name in names:
            col[:, names.index(o.name)] = unit[m]
        a_cols.append(col)
    return np.concatenate(r_parts), np.concatenate(a_cols)


@dataclasses.dataclass(frozen=True)
class AdequacyTest:
    """One adequacy test of one sensor (or of all sensors: the offset variant).

    Attributes
    ----------
    test
        ``"ljung_box"``, ``"runs"``, ``"slow_misfit"`` or ``"offset"``.
    sensor
        The sensor, or ``None`` for the offset variant of several sensors.
    statistic
        Q (Ljung–Box), z (runs), the correlation time in s (slow misfit), Δ log L (offset).
    df
        Degrees of freedom (χ² tests), lags for Ljung–Box; ``None`` otherwise.
    p_value, p_adjusted
        Raw and Holm-adjusted p-values (``None`` for the slow-misfit check).
    threshold
        The slow-misfit limit in s, or the log-likelihood gain limit (``None`` otherwise).
    passed
        Whether the test passed.
    """

    test: str
    sensor: str | None
    statistic: float
    df: int | None
    p_value: float | None
    p_adjusted: float | None
    threshold: float | None
    passed: bool


@dataclasses.dataclass(frozen=True)
class Adequacy:
    """The combined adequacy verdict (module docstring).

    Attributes
    ----------
    adequate
        No Holm-adjusted p-value below :data:`ALPHA`, no slow misfit.
    tests
        Every test, in order: per sensor Ljung–Box, runs, cumulative periodogram; then the
        offset variant; then each sensor's slow misfit.
    offset
        The offset variant, when fitted.
    alpha
        The family-wise level.
    """

    adequate: bool
    tests: tuple[AdequacyTest, ...]
    offset: OffsetVariant | None
    alpha: float = ALPHA

    @property
    def failed(self) -> tuple[AdequacyTest, ...]:
        """The tests that failed."""
        return tuple(t for t in self.tests if not t.passed)


def model_adequacy(
    pf: ProblemFit,
    dt: float,
    *,
    offset_sd: Mapping[str, float] | None = None,
    alpha: float = ALPHA,
) -> Adequacy:
    """Test a best fit's residuals against its noise model (module docstring).

    Parameters
    ----------
    pf
        The best fit (:func:`~invphys.fit.fit_problem`).
    dt
        The step of the observed series. [s]
    offset_sd
        Sensor → stated accuracy (prior sd of a free offset) for the offset variant;
        ``None`` or empty: no offset variant.
    alpha
        Family-wise level of the Holm-adjusted tests.

    Returns
    -------
    :class:`Adequacy`.
    """
    problem = pf.problem
    raw = raw_residuals(problem, pf.values)
    white = whitened_residuals(problem, pf.values, raw)
    off = offset_variant(pf, offset_sd, raw) if offset_sd else None
    sensors = []
    for o in problem.observations:
        lag1 = pf.rho[o.name] if o.noise == "ar1" else estimate_ar1(raw[o.name], o.mask)[1]
        sensors.append(SensorResiduals(o.name, white[o.name], o.noise, float(lag1), o.values.size))
    return adequacy_verdict(sensors, dt, off, alpha=alpha)


@dataclasses.dataclass(frozen=True)
class SensorResiduals:
    """What the adequacy tests need of one sensor's best-fit residuals.

    Attributes
    ----------
    name
        The sensor.
    white
        Its whitened residuals, valid samples only (:func:`whitened_residuals`). [-]
    noise
        ``"ar1"`` or ``"white"``.
    lag1
        The lag-1 correlation of its raw residuals (the fitted ρ for AR(1) errors). [-]
    n_steps
        The steps of its series, masked ones included (the window is ``n_steps × dt``).
    """

    name: str
    white: np.ndarray
    noise: str
    lag1: float
    n_steps: int


def adequacy_verdict(
    sensors, dt: float, off: OffsetVariant | None = None, *, alpha: float = ALPHA
) -> Adequacy:
    """The combined verdict from each sensor's whitened residuals and the offset variant
    (module docstring; :func:`model_adequacy` from a best fit).

    Parameters
    ----------
    sensors
        :class:`SensorResiduals`, one per sensor.
    dt
        The step of the observed series. [s]
    off
        The offset variant, or ``None``.
    alpha
        Family-wise level of the Holm-adjusted tests.
    """
    rows: list[dict] = []
    for s in sensors:
        w = np.asarray(s.white, dtype=float)
        n = w.size
        m = 1 if s.noise == "ar1" else 0
        lags = min(20, n // 5)
        if lags - m >= 1:
            q, p, _ = ljung_box(w, lags, m)
            rows.append(dict(test="ljung_box", sensor=s.name, statistic=q, df=lags - m, p=p))
        z, p, _ = runs_test(w)
        rows.append(dict(test="runs", sensor=s.name, statistic=z, df=None, p=p))
        if n >= 7:
            d, p, _ = cumulative_periodogram(w)
            rows.append(dict(test="periodogram", sensor=s.name, statistic=d, df=None, p=p))
    if off is not None:
        rows.append(
            dict(
                test="offset",
                sensor=None,
                statistic=off.delta_log_likelihood,
                df=len(off.offsets),
                p=off.p_value,
            )
        )
    adj = holm([r["p"] for r in rows]) if rows else np.zeros(0)
    tests = []
    for r, pa in zip(rows, adj, strict=True):
        ok = bool(pa >= alpha)
        if r["test"] == "offset":
            ok = ok or not r["statistic"] > OFFSET_GAIN
        tests.append(
            AdequacyTest(
                test=r["test"],
                sensor=r["sensor"],
                statistic=float(r["statistic"]),
                df=r["df"],
                p_value=float(r["p"]),
                p_adjusted=float(pa),
                threshold=OFFSET_GAIN if r["test"] == "offset" else None,
                passed=ok,
            )
        )
    for s in sensors:
        tau = correlation_time(float(s.lag1), dt)
        limit = min(SLOW_SECONDS, SLOW_FRACTION * s.n_steps * dt)
        tests.append(
            AdequacyTest("slow_misfit", s.name, tau, None, None, None, limit, not tau > limit)
        )
    return Adequacy(
        adequate=all(t.passed for t in tests), tests=tuple(tests), offset=off, alpha=alpha
    )
