"""Least-squares identification of one wire's plant parameters from recorded runs.

Residuals, stacked over every run: displacement ``(D_model + c_k - D_meas) / sigma_D``
on every frame and resistance ``(R_model - R_meas) / sigma_R`` on every frame
with a measured resistance; sigma_D and sigma_R are each run's noise levels
(:func:`smarig.fit.data.noise_level`), so both channels count by their
information. c_k is a displacement offset per run (the host zeroes the laser on
one noisy first frame), fitted alongside. The temperature is never compared.

:func:`fit` minimises with ``scipy.optimize.least_squares`` (trust-region
reflective, bounds from :mod:`smarig.fit.space`) and a forward-difference
Jacobian computed by replaying perturbed parameter sets
(:func:`smarig.fit.replay.replay_many`); it restarts from ``n_starts - 1``
further points (the best of a seeded random screen around the base) and keeps
the lowest cost. Before that, when the runs are more than their first heating
cycle, the major-loop parameters are fitted on the first cycles alone (stage 1)
and then the minor-loop relations alone on the full runs with the major loop
held there (stage 1b): the full fit then starts close enough for the loop
memory's jumps not to trap it (docs/fitting.md, "How the fit runs"). Uncertainties come from the Jacobian at the optimum:
cov = s^2 (J^T J)^-1 with s^2 the reduced chi-square (a pseudo-inverse: a
direction the data does not see gets an infinite variance). A parameter whose
standard error exceeds ``rel_tol`` of its yardstick (its value, or its scale for
temperatures, whose zero is arbitrary) is "undetermined": by default it is put
back to the base value and the fit is redone without it, with a warning; of
parameters the data sees only in a combination (two table points of the one
loop between them), one at a time, the weakest first, so the others carry it.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import time
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from smarig.fit.data import FitData, FitError, first_cycle_end_s, window
from smarig.fit.replay import Settled, replay, replay_runs
from smarig.fit.space import (
    Coordinates,
    apply,
    default_free,
    expand,
    get_value,
    parse_name,
    spec_for,
)
from smarig.fit.uncertainty import (
    ParamEstimate,
    assess,
    correlations,
    flag_spread,
    start_spread,
)
from smarig.parallel import Backend
from smarig.plant import WireParams

log = logging.getLogger(__name__)

FD_STEP = 1e-3  # finite-difference step, in units of each parameter's scale
# A parameter is "dead" when moving it by one scale unit changes the normalised residual
# vector by less than this (the sum of squares by less than its square): fixed before fitting.
SCREEN_EFFECT = 0.5
# Fields of the minor-loop relations (fitted in stage 2 only).
MINOR_LOOP_FIELDS = ("q_c", "e_c", "ms_s_c", "ms_f_c", "ms_poly", "increase_j", "increase_drop_k")


@dataclass(frozen=True)
class RunFit:
    """Per-run outcome: source, fitted displacement offset (mm) and RMS residuals (mm, ohm)."""

    source: str
    offset_mm: float
    rms_disp_mm: float
    rms_r_ohm: float
    sigma_disp_mm: float
    sigma_r_ohm: float
    n_frames: int


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit`.

    Attributes
    ----------
    wire : WireParams
        Fitted wire (base with the estimates applied; ambient of the first run).
    base : WireParams
    estimates : tuple of ParamEstimate
    runs : tuple of RunFit
    cost : float
        0.5 sum of squared normalised residuals at the optimum.
    reduced_chi2 : float
        2 cost / (residuals - parameters): about 1 when the model explains the data to the noise.
    start_costs : tuple of float
        Final cost of each start (the first is the base preset).
    nfev : int
        Residual evaluations of all starts.
    elapsed_s : float, s
    warnings : tuple of str
    correlations : tuple of (str, str, float)
        Pairs of free parameters correlated beyond 0.95.
    """

    wire: WireParams
    base: WireParams
    estimates: tuple[ParamEstimate, ...]
    runs: tuple[RunFit, ...]
    cost: float
    reduced_chi2: float
    start_costs: tuple[float, ...]
    nfev: int
    elapsed_s: float
    warnings: tuple[str, ...]
    correlations: tuple[tuple[str, str, float], ...]

    def estimate(self, name: str) -> ParamEstimate:
        for e in self.estimates:
            if e.name == name:
                return e
        raise KeyError(name)


class FitProblem:
    """Residuals and Jacobian of the stacked runs for one set of free parameter names.

    ``pool`` (of ``workers`` processes) replays the Jacobian's columns; without it,
    ``threads`` (a :class:`Threads`) replays them, and the runs of a residual evaluation,
    on several threads of this process (the compiled replay runs without the GIL). Every
    replay is the same call on the same numbers wherever it runs, so the residuals and
    the Jacobian are the same to the last bit.
    """

    def __init__(
        self,
        base: WireParams,
        names: list[str],
        runs: Sequence[FitData],
        pool: Executor | None = None,
        workers: int = 1,
        threads: Threads | None = None,
    ) -> None:
        self.base, self.names, self.runs = base, names, list(runs)
        self.pool, self.workers = pool, workers
        self.threads = threads if threads is not None and threads.n > 1 else None
        self._jcache: tuple[np.ndarray, np.ndarray] | None = None
        self.p = len(names)
        self.specs = [spec_for(n, base) for n in names]
        self.coords = Coordinates(tuple(names), base.ambient_c, base.h0_w_m2k, tuple(self.specs))
        self.masks = [np.isfinite(d.r_ohm) for d in self.runs]
        self.nfev = 0
        self.solutions: list[tuple[float, np.ndarray]] = []
        self._cache: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def n_params(self) -> int:
        return self.p + len(self.runs)

    def physical(self, x: np.ndarray) -> np.ndarray:
        """Free parameters in field units from the optimiser's vector (offsets dropped)."""
        return self.coords.to_physical(x[: self.p])

    def internal(self, phys: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        return np.concatenate([self.coords.to_internal(phys), offsets])

    def wire(self, x: np.ndarray) -> WireParams:
        return apply(self.base, self.names, self.physical(x))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi, _ = self.coords.bounds_scales()
        nr = len(self.runs)
        return np.concatenate([lo, [-0.2] * nr]), np.concatenate([hi, [0.2] * nr])

    def scales(self) -> np.ndarray:
        return np.concatenate([self.coords.bounds_scales()[2], [0.01] * len(self.runs)])

    def _stack(self, disp: list[np.ndarray], r: list[np.ndarray], x: np.ndarray) -> np.ndarray:
        parts = []
        for k, d in enumerate(self.runs):
            off = x[self.p + k]
            parts.append((disp[k] + off - d.disp_mm) / d.sigma_disp_mm)
            m = self.masks[k]
            parts.append((r[k][m] - d.r_ohm[m]) / d.sigma_r_ohm)
        return np.concatenate(parts)

    def residuals(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if self._cache is not None and np.array_equal(self._cache[0], x):
            return self._cache[1]
        w = self.wire(x)
        if self.threads is not None and len(self.runs) > 1:
            out = self.threads.map(lambda d: replay(w, d), self.runs)
        else:
            settled: Settled = {}
            out = [replay(w, d, settled=settled) for d in self.runs]
        f = self._stack([o.disp_mm for o in out], [o.r_ohm for o in out], x)
        self.nfev += 1
        self._cache = (x.copy(), f)
        return f

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if self._jcache is not None and np.array_equal(self._jcache[0], x):
            return self._jcache[1]
        f0 = self.residuals(x)
        lo, hi = self.bounds()
        steps = FD_STEP * self.scales()[: self.p]
        steps = np.where(x[: self.p] + steps > hi[: self.p], -steps, steps)
        wires = []
        for j in range(self.p):
            xj = x.copy()
            xj[j] += steps[j]
            wires.append(self.wire(xj))
        cols = []
        sims = self._replay_all(wires) if self.p else []
        for j in range(self.p):
            fj = self._stack([s[0][j] for s in sims], [s[1][j] for s in sims], x)
            cols.append((fj - f0) / steps[j])
        self.nfev += self.p
        jac = np.zeros((len(f0), self.n_params))
        if cols:
            jac[:, : self.p] = np.array(cols).T
        row = 0
        for k, d in enumerate(self.runs):
            jac[row : row + d.n, self.p + k] = 1.0 / d.sigma_disp_mm
            row += d.n + int(self.masks[k].sum())
        self._jcache = (x.copy(), jac)
        return jac

    def _replay_all(self, wires: list[WireParams]) -> list[tuple[np.ndarray, np.ndarray]]:
        """replay_many of every run, split over the worker processes when there is a pool
        (else over the threads, when there are several)."""
        if self.pool is not None and self.workers > 1 and len(wires) >= 2:
            n = self.workers
            chunks = [wires[i::n] for i in range(n)]
            futs = [self.pool.submit(_replay_chunk, c) for c in chunks if c]
            parts = [f.result() for f in futs]
        elif self.threads is not None and len(wires) >= 2:
            n = min(self.threads.n, len(wires))
            runs = self.runs
            parts = self.threads.map(lambda c: replay_runs(c, runs), [wires[i::n] for i in range(n)])
        else:
            return replay_runs(wires, self.runs)
        out = []
        for k in range(len(self.runs)):
            dd = np.empty((len(wires), self.runs[k].n))
            rr = np.empty_like(dd)
            for i, part in enumerate(parts):
                dd[i::n] = part[k][0]
                rr[i::n] = part[k][1]
            out.append((dd, rr))
        return out

    def x0(self) -> np.ndarray:
        phys = np.array([get_value(self.base, n) for n in self.names])
        return self.internal(phys, np.zeros(len(self.runs)))


class Threads:
    """``n`` threads of this process for the replays: ``n - 1`` in a pool, and the caller's."""

    def __init__(self, n: int) -> None:
        self.n = n
        self._pool = ThreadPoolExecutor(n - 1, thread_name_prefix="smarig-fit") if n > 1 else None

    def map(self, fn: Any, items: Sequence[Any]) -> list[Any]:
        """``[fn(it) for it in items]``, the first item in the calling thread meanwhile."""
        if self._pool is None or len(items) < 2:
            return [fn(it) for it in items]
        futs = [self._pool.submit(fn, it) for it in items[1:]]
        first = fn(items[0])
        return [first, *(f.result() for f in futs)]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()

    def __enter__(self) -> Threads:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


_WORKER_RUNS: list[FitData] = []


def _init_worker(runs: list[FitData]) -> None:
    global _WORKER_RUNS
    _WORKER_RUNS = runs


def _replay_chunk(wires: list[WireParams]) -> list[tuple[np.ndarray, np.ndarray]]:
    return replay_runs(wires, _WORKER_RUNS)


def _solve_start(
    job: tuple[WireParams, list[str], list[FitData], np.ndarray, int, int, bool],
) -> tuple[int, float, np.ndarray, int, tuple | None, tuple | None]:
    """One start of a multi-start, in a backend worker: (index, cost, x, nfev, caches); the
    caches (the last residuals and Jacobian, a few MB) only from the ``last`` start, the one
    whose caches the serial loop leaves behind."""
    base, names, runs, x0, max_nfev, k, last = job
    prob = FitProblem(base, names, runs)
    with _one_blas_thread():
        _solve(prob, [x0], max_nfev)
    cost, x = prob.solutions[0]
    if not last:
        return k, cost, x, prob.nfev, None, None
    return k, cost, x, prob.nfev, prob._cache, prob._jcache


def _solve(
    prob: FitProblem, starts: list[np.ndarray], max_nfev: int, backend: Backend | None = None
) -> tuple[np.ndarray, list[float]]:
    """least_squares from each start; the best point and every start's final cost.

    The optimiser sees v = (x - start) / scale, so every variable is in units of
    its scale and starts at 0: TRF's first trust region is then one scale unit
    (10 K, 10 % of h0, ...) instead of the size of the whole vector, and a weakly
    seen parameter cannot jump across its range on the first step.

    With a ``backend`` of several workers and several starts, the first start runs
    here (on ``prob``, whose caches hold the point it starts from, as in the serial
    loop) while the others run in the backend's workers, each on a fresh problem of
    the same runs; their costs, points, evaluation counts and the last start's
    caches are then taken as the serial loop would have left them, so the result
    is the serial one.
    """
    if backend is not None and backend.workers > 1 and len(starts) > 1:
        jobs = [(prob.base, prob.names, prob.runs, x0, max_nfev, k, k == len(starts) - 1)
                for k, x0 in enumerate(starts) if k > 0]
        remote = backend.map_unordered(_solve_start, jobs)
        _solve(prob, starts[:1], max_nfev)
        sols = {0: prob.solutions[0]}
        last: tuple = ()
        for k, cost, x, nfev, cache, jcache in remote:
            sols[k] = (cost, x)
            prob.nfev += nfev
            if k == len(starts) - 1:
                last = (cache, jcache)
        prob._cache, prob._jcache = last
        prob.solutions = [sols[k] for k in range(len(starts))]
        for k in range(len(starts)):
            log.info("start %d: cost %.6g", k, sols[k][0])
        best = min(range(len(starts)), key=lambda k: (sols[k][0], k))
        return sols[best][1], [c for c, _ in prob.solutions]
    lo, hi = prob.bounds()
    sc = prob.scales()
    best_x, best_cost, costs = None, np.inf, []
    prob.solutions = []
    for k, x0 in enumerate(starts):
        span = hi - lo
        x0 = np.clip(x0, lo + 1e-9 * span, hi - 1e-9 * span)

        def fun(v: np.ndarray, x0: np.ndarray = x0) -> np.ndarray:
            return prob.residuals(x0 + v * sc)

        def jac(v: np.ndarray, x0: np.ndarray = x0) -> np.ndarray:
            return prob.jacobian(x0 + v * sc) * sc

        sol = least_squares(
            fun,
            np.zeros_like(x0),
            jac=jac,
            bounds=((lo - x0) / sc, (hi - x0) / sc),
            method="trf",
            xtol=1e-8,
            ftol=1e-8,
            max_nfev=max_nfev,
        )
        log.info(
            "start %d: cost %.6g after %d evaluations (%s)", k, sol.cost, sol.nfev, sol.message
        )
        costs.append(float(sol.cost))
        prob.solutions.append((float(sol.cost), x0 + sol.x * sc))
        if sol.cost < best_cost:
            best_x, best_cost = x0 + sol.x * sc, float(sol.cost)
    assert best_x is not None
    return best_x, costs


def _starts(prob: FitProblem, x_base: np.ndarray, n_starts: int, seed: int) -> list[np.ndarray]:
    """The base point, then the best of a seeded random screen (4 candidates per extra start)."""
    starts = [x_base]
    if n_starts <= 1 or prob.p == 0:
        return starts
    rng = np.random.default_rng(seed)
    lo, hi = prob.bounds()
    sc = prob.scales()
    cands = []
    for _ in range(4 * (n_starts - 1)):
        x = x_base.copy()
        x[: prob.p] += rng.uniform(-1.0, 1.0, prob.p) * sc[: prob.p]
        x = np.clip(x, lo, hi)
        cands.append((float(np.sum(prob.residuals(x) ** 2)), x))
    cands.sort(key=lambda c: c[0])
    return starts + [c[1] for c in cands[: n_starts - 1]]


def fit(
    runs: Sequence[FitData],
    base: WireParams,
    free: Sequence[str] | None = None,
    *,
    n_starts: int = 2,
    seed: int = 0,
    rel_tol: float = 0.2,
    fix_undetermined: bool = True,
    max_nfev: int = 60,
    workers: int | None = None,
    backend: Backend | None = None,
) -> FitResult:
    """Fit the free parameters of ``base`` to ``runs``.

    Parameters
    ----------
    runs : sequence of FitData
        One or more runs of the same wire.
    base : WireParams
        Starting point and source of every fixed parameter.
    free : sequence of str, optional
        Free parameter names (:mod:`smarig.fit.space`); default :func:`default_free`.
    n_starts : int
        Starts of the optimiser (1 = the base only).
    seed : int
        Seed of the random screen of extra starts.
    rel_tol : float
        Largest standard error, as a fraction of a parameter's yardstick, that counts as determined.
    fix_undetermined : bool
        Put undetermined parameters back to the base value and refit the rest (with a warning);
        otherwise keep the fitted values and only flag them.
    max_nfev : int
        Residual evaluations per start (a Jacobian counts as one).
    workers : int, optional
        Processes for the finite-difference replays. Default: 2 (or the CPU count if
        smaller) when the runs have 4000 frames or more, else 1 (no pool); 1 when
        ``backend`` has several workers.
    backend : smarig.parallel.Backend, optional
        Where the starts of a multi-start run (``smarig fit --jobs/--dask``): the
        first here, the others in the backend's workers; the result is the serial
        one (:func:`_solve`). What runs here alone (the first-cycle stage, stage 1b,
        the screen, the assessment) then replays on as many threads as the backend
        has workers, up to the core count (:class:`Threads`; the same numbers).

    Raises
    ------
    FitError
        No runs, unknown free parameter names.
    """
    t0 = time.perf_counter()
    if not runs:
        raise FitError("fit: expected at least one run, got none")
    with _one_blas_thread():
        return _fit_pooled(runs, base, free, n_starts, seed, rel_tol, fix_undetermined,
                           max_nfev, workers, backend, t0)


def _one_blas_thread() -> Any:
    """The fit's linear algebra (least_squares' trust region, the covariance) on one BLAS
    thread, in this process and in a backend's workers alike: OpenBLAS on several threads
    splits its sums differently, so a start run in a worker (one thread, as joblib's
    workers are) would end in other last bits than the same start run here (seen on a
    4-start fit of two runs of about 3000 frames: the three workers' start costs differed
    in the 16th digit)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def _fit_pooled(
    runs: Sequence[FitData],
    base: WireParams,
    free: Sequence[str] | None,
    n_starts: int,
    seed: int,
    rel_tol: float,
    fix_undetermined: bool,
    max_nfev: int,
    workers: int | None,
    backend: Backend | None,
    t0: float,
) -> FitResult:
    names = expand(list(free) if free is not None else default_free(base), base)
    base = _with_ambient(base, runs[0].ambient_c)
    if workers is None and backend is not None and backend.workers > 1:
        workers = 1  # the starts are spread instead; no pool inside a pool
    if workers == 1 and backend is not None and backend.workers > 1:
        # what runs here alone (the first-cycle stage, the assessment) replays on as many
        # threads as the backend has workers (up to this machine's cores)
        n = min(backend.workers, os.cpu_count() or 1)
        with Threads(n) as threads:
            return _fit(runs, base, names, n_starts, seed, rel_tol, fix_undetermined, max_nfev,
                        None, 1, t0, backend, threads)
    if workers is None:
        workers = min(2, os.cpu_count() or 1) if sum(d.n for d in runs) >= 4000 else 1
    if workers > 1:
        ctx = multiprocessing.get_context("fork" if os.name == "posix" else "spawn")
        with ProcessPoolExecutor(
            workers, mp_context=ctx, initializer=_init_worker, initargs=(list(runs),)
        ) as pool:
            return _fit(
                runs,
                base,
                names,
                n_starts,
                seed,
                rel_tol,
                fix_undetermined,
                max_nfev,
                pool,
                workers,
                t0,
                backend,
            )
    return _fit(runs, base, names, n_starts, seed, rel_tol, fix_undetermined, max_nfev, None, 1, t0,
                backend)


def _subproblem(prob: FitProblem, x: np.ndarray, keep: list[str]) -> tuple[FitProblem, np.ndarray]:
    """The problem with only ``keep`` free, and the point carried over in optimiser coordinates.

    Carrying u (not x) matters when h0 is dropped: the transformation temperatures then
    become those of the equivalent wire at the base h0 (module Coordinates)."""
    new = FitProblem(prob.base, keep, prob.runs, prob.pool, prob.workers, prob.threads)
    u = np.array([x[prob.names.index(n)] for n in keep])
    return new, np.concatenate([u, x[prob.p :]])


def _fix_undetermined(
    prob: FitProblem,
    x: np.ndarray,
    rel_tol: float,
    fix: bool,
    max_nfev: int,
    warnings: list[str],
    fixed: list[str],
    stage: str,
    restart: bool = False,
    backend: Backend | None = None,
) -> tuple[FitProblem, np.ndarray, list[ParamEstimate], np.ndarray, float, int]:
    """Assess; while a parameter is undetermined, fix the worst one (all dead ones at once) and refit.

    The refit starts from the current point and, with ``restart``, also from the base (a
    fit that wandered along a valley of an undetermined parameter may have left the
    others somewhere odd); the better one is kept."""
    nfev = 0
    while True:
        est, cov, s2, ratio = assess(prob, x, rel_tol)
        bad = [e for e in est if not e.determined and not e.at_bound]
        if not (fix and bad):
            return prob, x, est, cov, s2, nfev
        unseen = [e for e in bad if not np.isfinite(e.sigma)]
        if unseen:
            # Parameters that move no residual go together; parameters that do, but only in
            # a combination (two table points of the one loop between them), one at a time,
            # the weakest first: the others then carry the combination.
            effect = np.linalg.norm(prob.jacobian(x)[:, : prob.p], axis=0) * prob.scales()[: prob.p]
            eff = {e.name: float(effect[prob.names.index(e.name)]) for e in unseen}
            drop = [e for e in unseen if eff[e.name] < SCREEN_EFFECT]
            if not drop:
                drop = [min(unseen, key=lambda e: eff[e.name])]
        else:
            drop = [est[int(np.argmax(ratio))]]
        for e in drop:
            warnings.append(
                f"{e.name}: undetermined by these runs ({stage}: standard error {e.sigma:.3g} "
                f"on {e.value:.4g}); fixed at the base value {e.base:.4g}"
            )
        fixed += [e.name for e in drop]
        prob, x = _subproblem(prob, x, [n for n in prob.names if n not in fixed])
        x, _ = _solve(prob, [x, prob.x0()] if restart else [x], max_nfev, backend)
        nfev += prob.nfev


def _fit(
    runs: Sequence[FitData],
    base: WireParams,
    names: list[str],
    n_starts: int,
    seed: int,
    rel_tol: float,
    fix_undetermined: bool,
    max_nfev: int,
    pool: Executor | None,
    workers: int,
    t0: float,
    backend: Backend | None = None,
    threads: Threads | None = None,
) -> FitResult:
    warnings: list[str] = []
    fixed: list[str] = []
    nfev = 0
    # Stage 1: the major-loop parameters on each run's first heating cycle (from rest; a
    # major loop when the run was designed well). Loop memory makes the full run's cost
    # jump with small parameter changes (which later loops "engage" flips), so stage 2
    # must start close; the first cycle has no memory and gives that start. What the first
    # cycles cannot determine (h0 on a slow profile, say) is fixed here already.
    prob = FitProblem(base, names, runs, pool, workers, threads)
    x_start = prob.x0()
    major = [n for n in names if parse_name(n)[0] not in MINOR_LOOP_FIELDS]
    cycles = [window(d, float(d.t_s[0]), first_cycle_end_s(d)) for d in runs]
    staged = bool(major) and sum(c.n for c in cycles) < 0.8 * sum(d.n for d in runs)
    if staged:
        p1 = FitProblem(base, major, cycles, threads=threads)
        x1, c1 = _solve(p1, [p1.x0()], max_nfev)
        # What the first cycles alone cannot pin down goes back to the base for the start
        # (the full runs may well determine it; nothing is fixed for good here).
        p1, x1, _, _, _, n1 = _fix_undetermined(
            p1, x1, rel_tol, True, max_nfev, [], [], "first cycle", restart=True, backend=backend
        )
        nfev += p1.nfev + n1
        log.info("stage 1 (first cycles, %d of %d parameters): cost %.6g", p1.p, len(major), c1[0])
        u1 = dict(zip(p1.names, x1[: p1.p], strict=True))
        for j, n in enumerate(prob.names):
            if n in u1:
                x_start[j] = u1[n]
    # Stage 1b: the minor-loop relations alone on the full runs, the major loop held at the
    # stage 1 point. Started from the base's loop relations with everything free, the full
    # fit trades the major loop against them and stops in a false minimum (docs/fitting.md).
    # Only after stage 1: without it the major loop is still at the base.
    minor = [n for n in names if parse_name(n)[0] in MINOR_LOOP_FIELDS]
    if minor and staged:
        x_start = _minor_stage(prob, x_start, minor, max_nfev)
        nfev += prob.nfev
    # Screen: a parameter that moves no residual at the start has nothing to be fitted to.
    jac0 = prob.jacobian(x_start)
    effect = np.linalg.norm(jac0[:, : prob.p], axis=0) * prob.scales()[: prob.p]
    dead = [n for n, e in zip(prob.names, effect, strict=True) if e < SCREEN_EFFECT]
    for n in dead:
        warnings.append(
            f"{n}: no effect on these runs at the base value {get_value(base, n):.4g} "
            "(e.g. no loop reaches the range it acts on); fixed at the base value"
        )
    if dead:
        fixed += dead
        nfev += prob.nfev
        prob, x_start = _subproblem(prob, x_start, [n for n in prob.names if n not in dead])
    x, costs = _solve(prob, _starts(prob, x_start, n_starts, seed), max_nfev, backend)
    nfev += prob.nfev
    spread = start_spread(prob, x, rel_tol)
    prob, x, est, cov, s2, n2 = _fix_undetermined(
        prob, x, rel_tol, fix_undetermined, max_nfev, warnings, fixed, "full runs"
    )
    nfev += n2
    est = [flag_spread(e, spread.get(e.name), warnings) for e in est]
    for e in est:
        if e.at_bound:
            warnings.append(
                f"{e.name}: at its bound ({e.value:.4g}, bounds {e.lower:.4g}..{e.upper:.4g}); "
                "its uncertainty is not meaningful"
            )
        elif not e.determined and e.name not in spread:
            warnings.append(
                f"{e.name}: undetermined by these runs (standard error {e.sigma:.3g} on "
                f"{e.value:.4g}); kept as fitted"
            )
    q = next((e for e in est if e.name == "q_c" and e.determined and not e.fixed), None)
    if q is not None and "e_c" not in prob.names:
        # Eq. 6-14 is a line MS_i = q xi_h + e; with e tied to q (space.with_values), a run
        # whose loops outside the polynomial range all peak near one xi_h pins only the
        # line's height there, and q then reads that height against the base's pinned
        # end at xi_h = 1 (docs/fitting.md: q_c -14.3 +- 0.09 against the truth's -32.7).
        pin = base.q_c + base.e_c - base.ms_c
        warnings.append(
            f"q_c: fitted with e_c tied to it (q + e - Ms kept at the base's {pin:.3g} K, so "
            "MS_i = Ms + that at a full loop): q_c is the slope through that end and the "
            "minor loops these runs hold outside the polynomial range; with one such loop "
            "height it is right only if the base's end is; free e_c too (--free) when the "
            "runs hold several"
        )
    all_specs = {n: spec_for(n, base) for n in names}
    out_est = list(est) + [
        ParamEstimate(
            n,
            get_value(base, n),
            get_value(base, n),
            float("inf"),
            all_specs[n].lower,
            all_specs[n].upper,
            False,
            False,
            True,
        )
        for n in fixed
    ]
    out_est.sort(key=lambda e: names.index(e.name))
    corr = correlations(prob, cov)
    wire = prob.wire(x)
    run_fits = _run_fits(prob, x)
    elapsed = time.perf_counter() - t0
    for w in warnings:
        log.warning("%s", w)
    return FitResult(
        wire,
        base,
        tuple(out_est),
        run_fits,
        float(0.5 * np.sum(prob.residuals(x) ** 2)),
        s2,
        tuple(costs),
        nfev,
        elapsed,
        tuple(warnings),
        corr,
    )


def _minor_stage(prob: FitProblem, x: np.ndarray, minor: list[str], max_nfev: int) -> np.ndarray:
    """``x`` with the ``minor`` parameters fitted on the full runs, every other one held.

    The held wire is ``prob``'s at ``x`` (physical values), so the sub-problem needs no
    hidden-temperature coordinates; what it cannot see keeps its value at ``x``."""
    held = prob.wire(x)
    sub = FitProblem(held, minor, prob.runs, prob.pool, prob.workers, prob.threads)
    jac0 = sub.jacobian(np.concatenate([sub.x0()[: sub.p], x[prob.p :]]))
    effect = np.linalg.norm(jac0[:, : sub.p], axis=0) * sub.scales()[: sub.p]
    seen = [n for n, e in zip(minor, effect, strict=True) if e >= SCREEN_EFFECT]
    if not seen:
        prob.nfev += sub.nfev
        return x
    sub = FitProblem(held, seen, prob.runs, prob.pool, prob.workers, prob.threads)
    xs, _ = _solve(sub, [np.concatenate([sub.x0()[: sub.p], x[prob.p :]])], max_nfev)
    prob.nfev += sub.nfev
    log.info("stage 1b (minor loops, %d parameters): cost %.6g", sub.p, sub.solutions[0][0])
    phys = prob.physical(x)
    got = dict(zip(seen, sub.physical(xs), strict=True))
    for j, n in enumerate(prob.names):
        if n in got:
            phys[j] = got[n]
    return prob.internal(phys, xs[sub.p :])


def _with_ambient(base: WireParams, ambient_c: float) -> WireParams:
    from dataclasses import replace

    return base if base.ambient_c == ambient_c else replace(base, ambient_c=ambient_c)


def _run_fits(prob: FitProblem, x: np.ndarray) -> tuple[RunFit, ...]:
    w = prob.wire(x)
    out = []
    for k, d in enumerate(prob.runs):
        rp = replay(w, d)
        off = float(x[prob.p + k])
        m = prob.masks[k]
        rms_d = float(np.sqrt(np.mean((rp.disp_mm + off - d.disp_mm) ** 2)))
        rms_r = (
            float(np.sqrt(np.mean((rp.r_ohm[m] - d.r_ohm[m]) ** 2))) if m.any() else float("nan")
        )
        out.append(RunFit(d.source, off, rms_d, rms_r, d.sigma_disp_mm, d.sigma_r_ohm, d.n))
    return tuple(out)
