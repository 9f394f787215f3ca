"""The fit: bounded least squares over one or more curves, with uncertainties.

Method. The free parameters (:mod:`fit.params`) are mapped to fit
variables x (ln of positive physical parameters; nuisance parameters
scaled linearly). The residual is the weighted, binned force difference
of :mod:`fit.residual`, concatenated over all curves: the curves share
one set of physical parameters, which is what makes the creep times
identifiable from curves at several speeds. It is minimised by
``scipy.optimize.least_squares`` (trust-region reflective, bounded).

Jacobian. Forward differences of step ``diff_step`` in x for the
parameters that need a solver run (the physical ones and the contact
offset), all in one parallel batch; the force offset and slope enter
linearly and get exact columns.

Starts. ``n_starts`` starting points: the case's values and
``n_starts - 1`` deterministic pseudo-random ones within a factor 3 of
them. When the adhesion is free and the case's JKR pull-off is more than
3x off the measured one, the second start takes the adhesion from the
measured pull-off instead (JKR, :func:`_adhesion_from_data`): a start
40x too adhesive spends the whole budget undoing its jumps. Each start
gets ``probe_nfev`` evaluations; the best is then run to convergence.

Convergence. The forward model's cost is rough on a fine scale: its
adaptive step control changes the computed curve by small jumps as the
parameters move (on the SLS round trip of tests/test_fit.py, steps of
0.25 % in E_0 change the cost by up to 0.4, where one sigma of E_0 costs
0.1). Trial steps the size of that roughness get rejected, the trust
region shrinks and scipy's ``xtol`` stops the run wherever that happens,
even far out in a weakly determined direction (there, with noise seeds
100-102, E_0 stopped 2.1x too high with "xtol satisfied" at cost 23.2,
while the cost falls steadily along the line to the minimum near the
truth, 16.4: no local minimum, a stall). So convergence is judged on
the statistical scale instead: at the end of a run the Gauss-Newton step
from the Jacobian (forward differences of 4 %, wider than the roughness)
is computed in units of each parameter's sigma (:func:`remaining_step`);
if any component exceeds ``converge_sigma`` the optimizer is restarted:
first the best of steps of 1-32 times the Gauss-Newton step along its
direction (:func:`_long_step`: steps far above the roughness), then a
fresh trust-region run from there (at most ``max_restarts`` times, and
only while it still moves). A fit that ends without meeting the criterion
says so in ``warnings`` (and ``optimizer.converged`` is false).

Uncertainties and identification: :mod:`fit.uncertainty`.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from fit import preprocess
from fit.data import Curve
from fit.forward import Drive, FitStopped, ForwardRunner, drive_for
from fit.params import DEFAULT_NUISANCE, WORK_KEY, Free, case_with, physical_free
from fit.quality import curve_quality, pull_off, quality_warnings
from fit.residual import Bins, bin_curve, robust_cost, robust_weights, sample_curve
from fit.uncertainty import identify, scaled_svd, uncertainty
from vecontact.case import Case
from vecontact.errors import CaseError

__all__ = ["CurveFit", "FitResult", "FitSettings", "FitStopped", "fit_curves", "remaining_step"]

log = logging.getLogger(__name__)



@dataclass(frozen=True)
class FitSettings:
    """Settings of a fit (defaults are what ``vecontact fit`` uses)."""

    n_bins: int = 40  # resampled points per segment
    n_knots: int = 12  # drive knots per segment
    n_starts: int = 3
    probe_nfev: int = 2  # evaluations per start before the best one is continued
    max_nfev: int = 30  # evaluations per optimizer run (the first and each restart)
    converge_sigma: float = 0.5  # converged: the Gauss-Newton step left is below this many sigma
    max_restarts: int = 4  # fresh optimizer runs from where one stopped short of convergence
    # forward-difference step in the fit variables. Wider than the cost's roughness (module
    # docstring "Convergence"): on the SLS round trip the Jacobian column of ln E_0 is
    # 99 / 22 / 25 / 17 / 18 (steps 0.005 / 0.01 / 0.02 / 0.04 / 0.08) at the truth: below
    # 0.04 the roughness divided by the step inflates it, and sigma(E_0) came out 1-5 % where
    # the stable value is 6-7 %; the contact offset's column behaves alike
    diff_step: float = 0.04
    workers: int | None = None  # processes (default min(2, CPUs))
    run_time_limit: float | None = 120.0  # s of CPU time per forward run (over it: rejected)
    max_time: float | None = None  # s of wall time for the whole fit (then: the best point so far)
    # the binned residual by default: with every sample (and its 3-4x smaller sigmas) the round
    # trips of the synthetic curves show the coarse fitting numerics' bias as 4-5 sigma pulls;
    # the quality block and its warnings always judge the fit at every sample
    residual: str = "bins"  # "bins" (fit.residual) or "samples" (every measured sample)
    loss: str = "linear"  # least_squares loss (fit.residual.LOSSES); soft_l1 or huber: robust
    f_scale: float = 3.0  # where the robust loss bends, in units of the sample noise
    coarse: bool = True  # coarse-but-converged numerics (fit.forward.FIT_COARSENING)
    grid_coarsening: float = 2.0  # frozen grid: this times the automatic finest spacing (coarse only)
    per_curve: bool = False  # nuisance parameters per curve instead of shared
    fix: tuple[str, ...] = ()  # nuisance keys held at their start value
    nuisance: tuple[str, ...] = DEFAULT_NUISANCE
    # without a physical key in ``free``: the material and A (True) or none (only the nuisance
    # parameters, the model held at the case's values)
    default_physical: bool = True
    # fit.forward.DRIVE_MODES: the h0 path (default), or the base through the cantilever ("base",
    # "auto"): on the JPK cell curve a cantilever-driven run at the frozen grid exceeded 120 s of
    # CPU where the h0 path takes 3 s, so the cantilever is not yet the default
    drive: str = "h0"
    contact: str = "auto"  # start of the contact offset: fit.preprocess.CONTACT_ESTIMATORS


@dataclass
class CurveFit:
    """Per-curve outcome (``fit.json`` ``curves``) and what the plots need."""

    curve: Curve
    bins: Bins
    model_raw: np.ndarray  # model force at every sample, N
    baseline_raw: np.ndarray  # fitted baseline at every sample, N
    h0_offset: float  # m
    pull_off_measured: float | None
    pull_off_fitted: float | None
    rms: float  # at the samples, N
    quality: dict = field(default_factory=dict)  # fit.quality.curve_quality

    def to_dict(self) -> dict:
        return {
            "file": self.curve.file,
            "n_points": len(self.curve),
            "spring_constant_N_per_m": self.curve.spring_constant,
            "pull_off_measured_N": self.pull_off_measured,
            "pull_off_fitted_N": self.pull_off_fitted,
            "rms_N": self.rms,
        }


@dataclass
class FitResult:
    case: Case  # the case with the fitted physical values
    free: list[Free]
    value: np.ndarray
    sigma: np.ndarray
    identified: np.ndarray
    correlation: np.ndarray
    residual_rms: float
    n_forward_runs: int
    wall_time: float
    curves: list[CurveFit]
    cost: float
    starts: list[dict] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    # nfev, njev (all runs), status, message (of the last), restarts, converged, step_to_go_sigma
    optimizer: dict = field(default_factory=dict)
    # "converged" (the statistical stopping rule met), "not converged" (the optimizer ended
    # short of it), "time limit" or "interrupted" (stopped: the best point so far)
    status: str = "converged"
    derived: dict = field(default_factory=dict)  # work of adhesion, Tabor parameter (+- sigma)

    def parameters(self) -> dict[str, dict]:
        return {
            f.key: {"value": float(v), "sigma": float(s), "identified": bool(i)}
            for f, v, s, i in zip(self.free, self.value, self.sigma, self.identified, strict=True)
        }


def _nuisance_free(curves: list[Curve], case: Case, settings: FitSettings,
                   bounds: dict[str, tuple[float, float] | None]) -> list[Free]:
    """The nuisance parameters: starts from the data, default bounds unless given."""
    groups = [[i] for i in range(len(curves))] if settings.per_curve else [list(range(len(curves)))]
    span_f = max(float(np.ptp(np.concatenate([c.force for c in curves]))), 1e-30)
    span_h = max(float(np.ptp(np.concatenate([c.h0 for c in curves]))), 20 * case.forces.z0)
    out = []
    for key in settings.nuisance:
        if key in settings.fix:
            continue
        for g in groups:
            name = key if not settings.per_curve else f"{key}[{g[0]}]"
            curve = g[0] if settings.per_curve else None
            if key == "data.force_offset":  # with a free slope: the offset of the tilted line
                tilted = "data.force_slope" in settings.nuisance and "data.force_slope" not in settings.fix
                start = float(np.mean([preprocess.offset_start(
                    curves[i], preprocess.tilt_start(curves[i]) if tilted else 0.0) for i in g]))
                out.append(Free(name, start, start - 2 * span_f, start + 2 * span_f, log=False,
                                scale=span_f, curve=curve))
            elif key == "data.h0_offset":
                start = float(np.mean([preprocess.contact_start(curves[i], settings.contact)
                                       for i in g]))
                for i in g:  # the drive must start out of contact
                    if curves[i].h0[0] + start <= 0:
                        raise CaseError(curves[i].file, (
                            f"the contact point estimate ({settings.contact}) puts the first sample "
                            "in contact: the approach has no far field before the contact, or its "
                            "baseline is tilted or drifting; try --contact-point onset, a larger "
                            "--window, or --free data.force_slope"))
                # the model must touch the sample within the data: its separation
                # h0 + offset is negative at the deepest sample (an offset past that
                # fits the far field alone and calls the curve contact-free)
                upper = min(start + span_h, min(-float(np.min(curves[i].h0)) for i in g))
                out.append(Free(name, min(start, upper), start - span_h, upper, log=False,
                                scale=case.forces.z0, curve=curve))
            elif key == "data.force_slope":  # start: the tilt of the far approach
                s = span_f / span_h
                start = float(np.mean([preprocess.tilt_start(curves[i]) for i in g]))
                out.append(Free(name, start, start - 10 * s, start + 10 * s, log=False, scale=s,
                                curve=curve))
            elif key == "data.retract_offset":
                out.append(Free(name, 0.0, -2 * span_f, 2 * span_f, log=False, scale=span_f,
                                curve=curve))
            elif key == "data.drag":
                v = max(float(np.max(np.abs(np.concatenate([curves[i].velocity for i in g])))), 1e-30)
                s = span_f / v
                out.append(Free(name, 0.0, -10 * s, 10 * s, log=False, scale=s, curve=curve))
            given = bounds.get(key)
            if given is not None:
                f = out[-1]
                start = min(max(f.start, given[0]), given[1])
                out[-1] = Free(f.key, start, given[0], given[1], log=False, scale=f.scale, curve=f.curve)
    return out


#: nuisance keys that enter the model linearly (exact Jacobian columns)
LINEAR_KEYS = ("data.force_offset", "data.force_slope", "data.drag", "data.retract_offset")


class _Problem:
    """Residual and Jacobian of the joint fit (caches the last model runs)."""

    def __init__(self, case: Case, curves: list[Curve], free: list[Free], settings: FitSettings,
                 runner: ForwardRunner):
        self.curves, self.free, self.settings, self.runner = curves, free, settings, runner
        self.best: np.ndarray | None = None  # the point of the lowest cost so far
        self.best_cost, self.best_models = math.inf, None
        self.bins = [bin_curve(c, settings.n_bins) for c in curves]  # the overlays; the residual's
        # points: every sample, or the bins (``settings.residual``)
        self.points = ([sample_curve(c) for c in curves] if settings.residual == "samples"
                       else self.bins)
        self.drives: list[Drive] = [drive_for(c, settings.n_knots, settings.drive) for c in curves]
        self.physical = [i for i, f in enumerate(free) if not f.is_nuisance]
        self.nonlinear = [i for i, f in enumerate(free) if f.base_key not in LINEAR_KEYS]
        self.case = case
        # coarse numerics: each curve's automatic grid at the first start that runs, coarsened
        # and frozen (:meth:`calibrate`); None until then
        self.grids: list[dict] | None = None if settings.coarse else [{} for _ in curves]
        self._cache: dict[bytes, list[np.ndarray]] = {}
        self.failures: list[str] = []
        self._jac_cache: dict[bytes, np.ndarray] = {}
        #: free key -> why the last Jacobian has no derivative of it (both sides failed)
        self.no_derivative: dict[str, str] = {}

    def calibrate(self, x: np.ndarray) -> list[str]:
        """Freeze each curve's grid at ``x`` (once); the failures' messages (then not frozen)."""
        if self.grids is not None:
            return []
        case = self.case_at(x)
        grids = self.runner.frozen_grids(
            [(case, d, self.nuisance(x, "data.h0_offset", c)) for c, d in enumerate(self.drives)],
            grid_coarsening=self.settings.grid_coarsening)
        failed = [g for g in grids if isinstance(g, str)]
        if not failed:
            self.grids = grids
        self.failures = failed
        return failed

    # -- parameters -----------------------------------------------------------
    def case_at(self, x: np.ndarray) -> Case:
        values = {self.free[i].key: float(self.free[i].from_x(x[i])) for i in self.physical}
        return case_with(self.case, values)

    def nuisance(self, x: np.ndarray, key: str, c: int) -> float:
        for f, xi in zip(self.free, x, strict=True):
            if f.base_key == key and (f.curve is None or f.curve == c):
                return float(f.from_x(xi))
        return 0.0

    # -- model ------------------------------------------------------------------
    def _tasks(self, x: np.ndarray, curves: list[int]):
        case = self.case_at(x)
        return [
            (case.with_overrides(self.grids[c]) if self.grids[c] else case, self.drives[c],
             self.nuisance(x, "data.h0_offset", c), self.curves[c].t)
            for c in curves
        ]

    def baseline_start(self, c: int) -> float:
        """The start estimate of curve ``c``'s force baseline, N."""
        return preprocess.offset_start(self.curves[c])

    def models(self, x: np.ndarray) -> list[np.ndarray]:
        """Model forces of every curve at ``x`` (NaN where the solver failed).

        Raises :class:`FitStopped` past the runner's deadline.
        """
        # the linear nuisance parameters do not change the model: the key is the rest of x
        key = np.asarray(x, float)[self.nonlinear].tobytes()
        if self.best is not None and key == self.best[self.nonlinear].tobytes():
            return self.best_models
        if key not in self._cache:
            if len(self._cache) > 8:
                self._cache.clear()
            out = self.runner.run(self._tasks(x, list(range(len(self.curves)))))
            self.failures = [m for m in out if isinstance(m, str)]
            for m in self.failures:
                log.info("forward run failed (trial point rejected): %s", m)
            self._cache[key] = [np.full(len(c), np.nan) if isinstance(m, str) else m
                                for c, m in zip(self.curves, out, strict=True)]
        return self._cache[key]

    def predicted(self, x: np.ndarray, models: list[np.ndarray]) -> list[np.ndarray]:
        """Model plus baseline at the residual's points of each curve, N."""
        out = []
        for c, (b, m) in enumerate(zip(self.points, models, strict=True)):
            out.append(b.project(m) + self.baseline(x, c, b))
        return out

    def baseline(self, x: np.ndarray, c: int, points) -> np.ndarray:
        """The fitted baseline of curve ``c`` at ``points`` (Samples, Bins or the Curve), N:
        offset, slope in the measured h0 and the drag ``-drag * dZ/dt``."""
        last = points.segment == points.segment.max()
        return (self.nuisance(x, "data.force_offset", c) + self.nuisance(x, "data.force_slope", c)
                * points.h0 - self.nuisance(x, "data.drag", c) * points.velocity
                + self.nuisance(x, "data.retract_offset", c) * last)

    def cost(self, r: np.ndarray) -> float:
        """The optimizer's cost of the residual ``r`` (the robust loss)."""
        return robust_cost(r, self.settings.loss, self.settings.f_scale)

    def weighted(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Residual and Jacobian at ``x`` scaled by the robust loss's weights
        (:func:`fit.residual.robust_weights`): what sigmas and the step to go use."""
        r, jac = self.residual(x), self.jacobian(x)
        w = np.sqrt(robust_weights(r, self.settings.loss, self.settings.f_scale))
        return r * w, jac * w[:, None]

    def residual(self, x: np.ndarray) -> np.ndarray:
        models = self.models(x)
        pred = self.predicted(x, models)
        r = np.concatenate([(p - b.force) / b.sigma for p, b in zip(pred, self.points, strict=True)])
        cost = self.cost(r)
        if cost < self.best_cost:  # finite only
            self.best, self.best_cost, self.best_models = np.array(x, float), cost, models
        return r

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        # the residual is linear in the linear nuisance parameters: the Jacobian depends on the
        # rest of x only (and the best start's last Jacobian is asked for again)
        key = np.asarray(x, float)[self.nonlinear].tobytes()
        if key not in self._jac_cache:
            self.no_derivative = {}
            self._jac_cache = {key: self._jacobian(x)}
        return self._jac_cache[key].copy()

    def _jacobian(self, x: np.ndarray) -> np.ndarray:
        r0 = self.residual(x)
        jac = np.zeros((len(r0), len(x)))
        sizes = np.cumsum([0] + [len(b.force) for b in self.points])
        h = self.settings.diff_step
        batch, where = [], []
        for j, f in enumerate(self.free):
            if f.base_key in LINEAR_KEYS:
                for c, b in enumerate(self.points):
                    if f.curve is None or f.curve == c:
                        unit = {"data.force_offset": np.ones_like(b.h0), "data.force_slope": b.h0,
                                "data.drag": -b.velocity,
                                "data.retract_offset": (b.segment == b.segment.max()) * 1.0}[f.base_key]
                        jac[sizes[c]:sizes[c + 1], j] = f.scale * unit / b.sigma
                continue
            step = h if x[j] + h <= f.x_bounds[1] else -h
            xp = x.copy()
            xp[j] += step
            cs = [f.curve] if f.curve is not None else list(range(len(self.curves)))
            batch += self._tasks(xp, cs)
            where += [(j, c, step, xp) for c in cs]
        base = self.models(x)
        out = self.runner.run(batch) if batch else []
        failed = [i for i, m in enumerate(out) if isinstance(m, str)]
        if failed:  # a failed perturbed run: difference to the other side instead
            retry = []
            for i in failed:
                j, c, step, xp = where[i]
                xp = xp.copy()
                xp[j] -= 2 * step
                where[i] = (j, c, -step, xp)
                retry += self._tasks(xp, [c])
            for i, m in zip(failed, self.runner.run(retry), strict=True):
                out[i] = m
        for (j, c, step, _xp), m in zip(where, out, strict=True):
            if isinstance(m, str):
                log.warning("no derivative of %s on curve %d: %s", self.free[j].key, c, m)
                self.no_derivative[self.free[j].key] = m
                continue
            b = self.points[c]
            pred = b.project(m)
            pred0 = b.project(base[c])
            jac[sizes[c]:sizes[c + 1], j] = (pred - pred0) / b.sigma / step
        return jac


def _starts(free: list[Free], n: int) -> list[np.ndarray]:
    x0 = np.array([float(f.to_x(f.start)) for f in free])
    lo = np.array([f.x_bounds[0] for f in free])
    hi = np.array([f.x_bounds[1] for f in free])
    out = [x0]
    rng = np.random.default_rng(20011)  # deterministic: a rerun gives the same fit
    logs = np.array([f.log for f in free])
    for _ in range(n - 1):
        x = x0 + logs * rng.uniform(-math.log(3), math.log(3), len(free))
        out.append(np.clip(x, lo + 1e-9, hi - 1e-9))
    return out


def _gauss_newton_step(jac: np.ndarray, res: np.ndarray, free: list[Free], x: np.ndarray) -> np.ndarray:
    """Step (in x) of the linearised problem at ``x``, held inside the bounds.

    Through the column-scaled SVD (:func:`fit.uncertainty.scaled_svd`;
    directions below its cutoff dropped); parameters at a bound that the
    step pushes out of it are held there, and every component is clipped
    to its bound.
    """
    lo = np.array([f.x_bounds[0] for f in free])
    hi = np.array([f.x_bounds[1] for f in free])
    step = np.zeros(len(x))
    active = np.ones(len(x), bool)
    for _ in range(len(x)):
        u, sv, vt, scale, good = scaled_svd(jac[:, active])
        step[:] = 0.0
        step[active] = (vt[good].T @ ((u[:, good].T @ -res) / sv[good])) / scale
        out = active & (((x - lo < 1e-3) & (step < 0)) | ((hi - x < 1e-3) & (step > 0)))
        if not out.any() or active.sum() <= 1:
            break
        active &= ~out
    return np.clip(x + step, lo, hi) - x


def remaining_step(jac: np.ndarray, res: np.ndarray, free: list[Free], x: np.ndarray) -> np.ndarray:
    """Gauss-Newton step still to go from ``x``, per parameter in units of its sigma.

    The components of :func:`_gauss_newton_step` divided by each
    parameter's sigma (:func:`fit.uncertainty.uncertainty`; 0 where sigma is
    infinite). Dimensionless, >= 0.
    """
    step = _gauss_newton_step(jac, res, free, x)
    sd, _ = uncertainty(jac, res, len(x))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.isfinite(sd) & (sd > 0), np.abs(step) / sd, 0.0)


#: step lengths (in Gauss-Newton steps) tried along the Gauss-Newton direction at a restart
LONG_STEPS = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0)


def _long_step(problem: _Problem, x: np.ndarray, jac: np.ndarray, res: np.ndarray) -> np.ndarray:
    """The best of ``x`` and ``x + a * step`` for a in :data:`LONG_STEPS` (clipped to the bounds).

    Where the optimizer stalled, the Gauss-Newton step is short of the
    minimum (the linearisation bends away in a curved, weakly determined
    valley: on the SLS round trip 0.064 in ln E_0 where the minimum was 0.75
    away) and comparable to the cost's roughness, so trial steps of its size
    are rejected. Steps of up to 32 of them are far above that roughness.
    """
    lo = np.array([f.x_bounds[0] for f in problem.free])
    hi = np.array([f.x_bounds[1] for f in problem.free])
    step = _gauss_newton_step(jac, res, problem.free, x)
    best, best_cost = x, problem.cost(problem.residual(x))
    for a in LONG_STEPS:
        trial = np.clip(x + a * step, lo, hi)
        r = problem.residual(trial)
        cost = problem.cost(r) if np.all(np.isfinite(r)) else math.inf
        if cost < best_cost:
            best, best_cost = trial, cost
    return best


#: the keys that set the adhesion, scaled down by the gentler starts
ADHESION_KEYS = ("forces.hamaker", WORK_KEY)
#: factors on the adhesion (the Hamaker constant) of the gentler starts, tried in turn when
#: the forward model fails at every regular start
GENTLE_FACTORS = (0.1, 0.01, 0.001)


def _finite(r: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(r)))


def _describe(problem: _Problem, x: np.ndarray) -> str:
    """The physical parameters at ``x`` and their Tabor parameter, for messages."""
    from forces import tabor_parameter

    case = problem.case_at(x)
    E = case.material.E_inf
    mu = tabor_parameter(case.radius, case.forces.hamaker, case.forces.z0, E)
    return (f"R = {case.radius:.3g} m, A = {case.forces.hamaker:.3g} J, z0 = {case.forces.z0:.3g} m, "
            f"E_inf = {E:.3g} Pa: Tabor parameter {mu:.3g}")


def _adhesion_from_data(problem: _Problem, x: np.ndarray) -> np.ndarray | None:
    """``x`` with the free adhesion key set from the measured pull-off (JKR:
    ``F = 1.5 pi R w``), or None: no free adhesion key, no measured pull-off,
    or the case's JKR pull-off within a factor 3 of the measured one."""
    from forces import work_of_adhesion

    free = [j for j, f in enumerate(problem.free) if f.key in ADHESION_KEYS]
    pull = _measured_pull_offs(problem)
    if not free or not pull:
        return None
    case = problem.case_at(x)
    w_case = work_of_adhesion(case.forces.hamaker, case.forces.z0)
    w_data, a_data = _jkr_adhesion(float(np.median(pull)), case)
    if abs(math.log(w_data / w_case)) <= math.log(3.0):
        return None
    y = x.copy()
    for j in free:
        f = problem.free[j]
        value = w_data if f.key == WORK_KEY else a_data
        lo, hi = f.x_bounds
        y[j] = float(np.clip(f.to_x(value), lo + 1e-9, hi - 1e-9))
    return y


def _gentle(problem: _Problem, x: np.ndarray) -> list[np.ndarray]:
    """Starts like ``x`` with the adhesion scaled down (:data:`GENTLE_FACTORS`), if A is free."""
    free = [j for j, f in enumerate(problem.free) if f.key in ADHESION_KEYS]
    out = []
    for factor in GENTLE_FACTORS:
        y = x.copy()
        for j in free:
            lo = problem.free[j].x_bounds[0]
            y[j] = max(x[j] + math.log(factor), lo + 1e-9)
        if free and not any(np.array_equal(y, z) for z in out):
            out.append(y)
    return out


def _runnable_starts(problem: _Problem, settings: FitSettings) -> tuple[list[np.ndarray], list[str]]:
    """The starts at which the forward model runs, and notes on the ones it did not.

    The regular starts first (:func:`_starts`); if none runs, the gentler
    ones (:func:`_gentle`). If none of those runs either, the parameter
    region is out of the model's reach: a :class:`CaseError` (exit 2) that
    says where it failed and why, and what the data suggest.
    """
    starts, notes, failures = _starts(problem.free, settings.n_starts), [], []
    from_data = _adhesion_from_data(problem, starts[0])
    if from_data is not None and len(starts) > 1:
        starts[1] = from_data
        notes.append("start 1 takes the adhesion from the measured pull-off (JKR): "
                     + _describe(problem, from_data))
    ok = []
    for i, x in enumerate(starts):
        if not problem.calibrate(x) and _finite(problem.residual(x)):
            ok.append(x)
        else:
            failures.append(f"start {i} ({_describe(problem, x)}): {'; '.join(problem.failures)}")
    if ok:
        notes += [f"the forward model failed at {f}; that start was dropped" for f in failures]
        return ok, notes
    for y in _gentle(problem, starts[0]):
        if not problem.calibrate(y) and _finite(problem.residual(y)):
            notes.append("the forward model failed at every start (" + " | ".join(failures)
                         + f"); the fit started from a gentler one, {_describe(problem, y)}")
            return [y], notes
        failures.append(f"gentler start ({_describe(problem, y)}): {'; '.join(problem.failures)}")
    raise CaseError("start values", _region_message(problem, failures))


def _region_message(problem: _Problem, failures: list[str]) -> str:
    """Why no start ran, and what the data say about the adhesion (module docstring)."""
    from forces import work_of_adhesion

    case = problem.case
    pull = _measured_pull_offs(problem)
    hint = ""
    if pull:
        w, a_data = _jkr_adhesion(max(pull), case)
        hint = (f" The measured pull-off ({max(pull):.3g} N) corresponds to a work of adhesion of "
                f"about {w:.3g} J/m^2 (JKR), A = {a_data:.3g} J at z0 = {case.forces.z0:.3g} m, against "
                f"{work_of_adhesion(case.forces.hamaker, case.forces.z0):.3g} J/m^2 in the case.")
    free = {f.key for f in problem.free}
    advice = ("start the adhesion (forces.hamaker or forces.work_of_adhesion) lower, or give the "
              "surface force a longer effective range (forces.z0), see docs/fit.md 'Fitting your own curve'")
    if not free & set(ADHESION_KEYS):
        advice = "free forces.hamaker (--free ...,forces.hamaker) or " + advice
    return ("the model cannot be computed at the starting values: the forward run failed at "
            + " | ".join(failures) + "." + hint + f" To fit: {advice}.")


def _measured_pull_offs(problem: _Problem) -> list[float]:
    """The measured pull-offs (N, > 0) of the curves that have a retract and let go."""
    pull = [_measured_pull_off(c, problem.baseline_start(i)) for i, c in enumerate(problem.curves)
            if c.n_segments > 1]
    return [p for p in pull if p is not None]


def _jkr_adhesion(pull_off: float, case: Case) -> tuple[float, float]:
    """Work of adhesion (J/m^2) and Hamaker constant (J, at the case's z0) of a
    JKR pull-off (N): ``F = 1.5 pi R w``, and the model's ``w = A / (16 pi z0^2)``."""
    w = 2 * pull_off / (3 * math.pi * case.radius)
    return w, w * 16 * math.pi * case.forces.z0**2


def _measured_pull_off(curve: Curve, baseline: float) -> float | None:
    """Pull-off (N, > 0) of the retract, against ``baseline``; None without tension."""
    return pull_off((curve.force - baseline)[curve.retract])


def _probe(problem: _Problem, starts: list[np.ndarray], settings: FitSettings,
           opts: dict) -> tuple[np.ndarray, list[dict]]:
    """The best of ``starts`` after ``probe_nfev`` evaluations each (itself if only one)."""
    if len(starts) == 1:
        return starts[0], []
    tried = []
    for i, x in enumerate(starts):
        r = least_squares(problem.residual, x, max_nfev=settings.probe_nfev, **opts)
        tried.append({"start": i, "cost": float(r.cost), "x": r.x})
        log.info("start %d: cost %.4g", i, r.cost)
    return min(tried, key=lambda d: d["cost"])["x"], tried


@dataclass
class _Run:
    """Where the optimizer ended (the last ``least_squares`` result) and its counts."""

    res: object
    nfev: int = 0
    njev: int = 0
    restarts: int = 0
    to_go: np.ndarray | None = None


def _converge(problem: _Problem, x: np.ndarray, settings: FitSettings, opts: dict) -> _Run:
    """``least_squares`` from ``x``, restarted while it stops short (module docstring)."""
    res = least_squares(problem.residual, x, max_nfev=settings.max_nfev, **opts)
    run = _Run(res, res.nfev, res.njev or 0, 0, remaining_step(*problem.weighted(res.x)[::-1],
                                                               problem.free, res.x))
    while run.to_go.max() > settings.converge_sigma and run.restarts < settings.max_restarts:
        log.info("optimizer stopped %.2g sigma short (%s): restart", run.to_go.max(), run.res.message)
        stopped = run.res.x
        r_w, jac_w = problem.weighted(stopped)
        moved = _long_step(problem, stopped, jac_w, r_w)
        res = least_squares(problem.residual, moved, max_nfev=settings.max_nfev, **opts)
        run.res, run.nfev = res, run.nfev + res.nfev + len(LONG_STEPS)
        run.njev, run.restarts = run.njev + (res.njev or 0), run.restarts + 1
        run.to_go = remaining_step(*problem.weighted(res.x)[::-1], problem.free, res.x)
        if np.array_equal(res.x, stopped):  # nothing moved: another restart would repeat it
            break
    return run


def _curve_fits(problem: _Problem, x: np.ndarray, models: list[np.ndarray]) -> list[CurveFit]:
    """Per-curve outcome at ``x``: the :func:`fit.quality.curve_quality` numbers."""
    out = []
    for c, (curve, b, m) in enumerate(zip(problem.curves, problem.bins, models, strict=True)):
        base = problem.baseline(x, c, curve)
        offset = problem.nuisance(x, "data.h0_offset", c)
        q = curve_quality(curve, m, base, offset)
        out.append(CurveFit(
            curve=curve, bins=b, model_raw=m, baseline_raw=base, h0_offset=offset,
            pull_off_measured=q["pull_off_measured_N"], pull_off_fitted=q["pull_off_fitted_N"],
            rms=q["rms_N"], quality=q,
        ))
    return out


#: d ln(quantity) / d ln(parameter) of the work of adhesion w = A / (16 pi z0^2) and the
#: Tabor parameter mu = (R w^2 / ((E_inf/2)^2 z0^3))^(1/3), for A or w as the adhesion key
_LOG_GRADIENT = {
    "forces.hamaker": {"work_of_adhesion": {"forces.hamaker": 1.0, "forces.z0": -2.0},
                       "tabor_parameter": {"forces.hamaker": 2 / 3, "forces.z0": -7 / 3}},
    WORK_KEY: {"work_of_adhesion": {WORK_KEY: 1.0},
               "tabor_parameter": {WORK_KEY: 2 / 3, "forces.z0": -1.0}},
}
_TABOR_MORE = {"geometry.radius": 1 / 3, "material.E": -2 / 3, "material.E_inf": -2 / 3}


def _derived(problem: _Problem, case: Case, sd_x: np.ndarray, corr: np.ndarray) -> dict:
    """Work of adhesion (J/m^2) and Tabor parameter of ``case`` with sigmas (delta method
    on the ln-parameters; null where a contributing sigma is undetermined)."""
    from forces import tabor_parameter

    keys = [f.key for f in problem.free]
    adhesion = WORK_KEY if WORK_KEY in keys else "forces.hamaker"
    values = {"work_of_adhesion": case.work_of_adhesion,
              "tabor_parameter": tabor_parameter(case.radius, case.forces.hamaker, case.forces.z0,
                                                 case.material.E_inf)}
    out = {}
    for name, value in values.items():
        grad_of = dict(_LOG_GRADIENT[adhesion][name])
        if name == "tabor_parameter":
            grad_of.update(_TABOR_MORE)
        g = np.array([grad_of.get(k, 0.0) if f.log else 0.0 for k, f in zip(keys, problem.free, strict=True)])
        used = g != 0
        if not used.any():
            sigma = 0.0
        elif not np.all(np.isfinite(sd_x[used])):
            sigma = None
        else:
            c = corr[np.ix_(used, used)] * np.outer(sd_x[used], sd_x[used])
            sigma = float(value * math.sqrt(max(float(g[used] @ c @ g[used]), 0.0)))
        out[name] = {"value": float(value), "sigma": sigma}
    out["work_of_adhesion"]["unit"] = "J/m^2"
    return out


def _contact_moves(problem: _Problem, x: np.ndarray) -> list[float]:
    """Per curve, how far the fitted contact offset moved from its start, m."""
    out = []
    for c in range(len(problem.curves)):
        start = next((f.start for f in problem.free if f.base_key == "data.h0_offset"
                      and (f.curve is None or f.curve == c)), None)
        out.append(0.0 if start is None else problem.nuisance(x, "data.h0_offset", c) - start)
    return out


def _sigmas(problem: _Problem, run: _Run | None, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sigmas (fit variables) and correlation at ``x``; none if the run did not end there
    (a stopped fit: no Jacobian at the best point, and no run may start)."""
    if run is not None and run.res is not None and np.array_equal(run.res.x, x):
        r_w, jac_w = problem.weighted(x)
        return uncertainty(jac_w, r_w, len(x))
    return np.full(len(x), np.inf), np.full((len(x), len(x)), np.nan)


#: the optimization ran to its end (converged or not), as opposed to being stopped
FINISHED = "finished"


def _run_warnings(problem: _Problem, run: _Run | None, to_go: np.ndarray, status: str,
                  converged: bool, settings: FitSettings) -> list[str]:
    """How the optimizer ended, first (a stop or a non-convergence), and rejected runs."""
    out = []
    if status != FINISHED:
        out.append(f"the fit was stopped ({status}) before it converged: the values are the "
                   "best point so far, not a minimum")
    elif problem.no_derivative:
        out.append("the fit did not converge: the forward model failed on both sides of the last "
                   "point in " + "; ".join(f"{k} ({why})" for k, why in problem.no_derivative.items())
                   + ", so the step still to go is unknown there and the values and sigmas are "
                   "not known to be a minimum")
    elif not converged:
        worst = int(np.argmax(to_go))
        out.append(
            f"the fit did not converge: the optimizer stopped ({run.res.message.rstrip('.')}; "
            f"{run.restarts} restart(s), {run.nfev} evaluations) with a Gauss-Newton step of "
            f"{to_go[worst]:.2g} sigma still to go in {problem.free[worst].key}; the values and "
            "sigmas are not a minimum (try more --starts or --max-nfev)")
    if problem.runner.n_timed_out:
        out.append(f"{problem.runner.n_timed_out} forward run(s) exceeded the CPU time limit of "
                   f"{settings.run_time_limit:g} s and were rejected as trial points")
    return out


def _optimizer_record(problem: _Problem, run: _Run | None, to_go: np.ndarray, status: str,
                      converged: bool) -> dict:
    res = run.res if run is not None else None
    return {"nfev": int(run.nfev) if run else 0, "njev": int(run.njev) if run else 0,
            "status": int(res.status) if res is not None else None,
            "message": str(res.message) if res is not None else status,
            "restarts": run.restarts if run else 0, "converged": converged,
            "step_to_go_sigma": float(to_go.max()), "n_timed_out_runs": problem.runner.n_timed_out}


def _assemble(problem: _Problem, run: _Run | None, x: np.ndarray, tried: list[dict],
              notes: list[str], settings: FitSettings, started: float,
              status: str = FINISHED) -> FitResult:
    """The :class:`FitResult` at ``x``; ``status``: how the optimization ended (:data:`FINISHED`,
    or the reason it was stopped)."""
    params, curves, case = problem.free, problem.curves, problem.case
    models = problem.models(x)
    sd_x, corr = _sigmas(problem, run, x)
    value = np.array([float(f.from_x(xi)) for f, xi in zip(params, x, strict=True)])
    sigma = np.array([v * s if f.log else f.scale * s for f, v, s in zip(params, value, sd_x, strict=True)])
    identified, id_warnings = identify(params, x, sd_x, value, sigma, z0=case.forces.z0,
                                       force_range=float(np.ptp(np.concatenate([c.force for c in curves]))),
                                       h0_range=float(np.ptp(np.concatenate([c.h0 for c in curves]))))
    to_go = run.to_go if run is not None and run.to_go is not None else np.full(len(x), np.inf)
    # a parameter without a derivative has an unknown step to go, not zero
    converged = (status == FINISHED and bool(to_go.max() <= settings.converge_sigma)
                 and not problem.no_derivative)
    warnings = _run_warnings(problem, run, to_go, status, converged, settings) + id_warnings + notes
    fitted_case = case_with(case, {params[i].key: value[i] for i in problem.physical})
    material = fitted_case.material
    for i, f in enumerate(params):
        if f.key == "material.E_0" and material.sls_E_inf is not None and material.E_0 != value[i]:
            # held at 1.001 E_inf (fit.params.case_with): report what the model used
            value[i], identified[i] = material.E_0, False
            warnings.append("material.E_0 fell to E_inf: the data show no relaxation at these "
                            "speeds (an elastic body fits as well)")
    curve_fits = _curve_fits(problem, x, models)
    warnings += quality_warnings([cf.quality for cf in curve_fits], _contact_moves(problem, x))
    all_diff = np.concatenate([cf.model_raw + cf.baseline_raw - cf.curve.force for cf in curve_fits])
    return FitResult(
        case=fitted_case, free=params, value=value, sigma=sigma,
        identified=np.array(identified), correlation=corr,
        residual_rms=float(np.sqrt(np.mean(all_diff**2))), n_forward_runs=problem.runner.n_runs,
        wall_time=time.perf_counter() - started, curves=curve_fits, cost=problem.cost(problem.residual(x)),
        starts=[{"start": d["start"], "cost": d["cost"]} for d in tried], warnings=warnings,
        optimizer=_optimizer_record(problem, run, to_go, status, converged),
        status=("converged" if converged else "not converged") if status == FINISHED else status,
        derived=_derived(problem, fitted_case, sd_x, corr),
    )


def fit_curves(case: Case, curves: list[Curve], free: dict[str, tuple[float, float] | None] | None = None,
               settings: FitSettings | None = None, *, progress=None) -> FitResult:
    """Fit the free parameters of ``case`` to ``curves`` (module docstring).

    Parameters
    ----------
    case
        Fixed parameters and the starting values; its drive is replaced by
        each curve's measured trajectory.
    curves
        Measured curves (:func:`fit.data.read_curve`).
    free
        ``{key: (lo, hi) or None}`` from :func:`fit.params.parse_free`;
        empty or None: the material and the Hamaker constant. Nuisance
        keys given here are freed in addition to the defaults.
    settings
        :class:`FitSettings`.
    progress
        Called with the number of forward runs done so far.

    Raises
    ------
    CaseError
        No curve, or the forward model runs at none of the starts (the
        message says where it failed).

    A fit stopped by ``settings.max_time`` or by an interrupt
    (KeyboardInterrupt, which the command raises on SIGTERM too) returns
    the best point so far with ``status`` "time limit" / "interrupted".
    """
    settings = settings or FitSettings()
    free = dict(free or {})
    if not curves:
        raise CaseError("DATA", "at least one curve is needed")
    extra = tuple(k for k in free if k.startswith("data.") and k not in settings.nuisance)
    settings = FitSettings(**{**settings.__dict__, "nuisance": settings.nuisance + extra})
    physical = (physical_free(case, free) if settings.default_physical
                or any(not k.startswith("data.") for k in free) else [])
    params = physical + _nuisance_free(curves, case, settings, free)
    started = time.perf_counter()
    deadline = None if settings.max_time is None else started + settings.max_time
    with ForwardRunner(settings.workers, coarse=settings.coarse,
                       time_limit=settings.run_time_limit, deadline=deadline) as runner:
        runner.on_run = progress
        problem = _Problem(case, curves, params, settings, runner)
        lo = np.array([f.x_bounds[0] for f in params])
        hi = np.array([f.x_bounds[1] for f in params])
        # scipy's xtol is relative to |x| (~10-50 for ln-parameters): 1e-4 stops at steps of
        # ~0.1-0.5 %, below the sigmas of the round trips
        opts = dict(jac=problem.jacobian, bounds=(lo, hi), method="trf", x_scale=1.0,
                    ftol=1e-6, xtol=1e-4, gtol=1e-8, loss=settings.loss, f_scale=settings.f_scale)
        run, tried, notes = None, [], []
        try:
            starts, notes = _runnable_starts(problem, settings)
            best, tried = _probe(problem, starts, settings, opts)
            run = _converge(problem, best, settings, opts)
            x, status = run.res.x, FINISHED
        except (FitStopped, KeyboardInterrupt) as exc:
            if problem.best is None and isinstance(exc, FitStopped):
                raise CaseError("--max-time", f"no forward run finished within {settings.max_time:g} s "
                                "of wall time: nothing to report; allow more") from None
            if problem.best is None:
                raise
            runner.close(kill=True)
            x, status = problem.best, getattr(exc, "reason", "interrupted")
        return _assemble(problem, run, x, tried, notes, settings, started, status)
