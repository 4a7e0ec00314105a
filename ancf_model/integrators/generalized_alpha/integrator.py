"""The ``GeneralizedAlpha`` integrator: the contract of ``integrators.base`` over the compiled drivers
(a fully compiled system) or the Python driver (any other); its state packed into the arrays the kernels
write."""
import numpy as np

from ..base import Integrator, IntegratorState, StepResult
from ...native.abi import N_INFO, format_message
from .method import (OK, O_AM, O_AF, O_GAMMA, O_BETA, O_HMAX, O_HMIN, O_TOL, O_NTOL, O_MAXIT,
                    O_NEWTON, O_REFRESH, O_ADAPTIVE, O_SCALE, O_HFIXED, O_PRED, O_HALVINGS, O_BREAK,
                    PREDICTORS, N_OPTIONS, S_T, S_HPREV, S_HASPREV, S_LUH, S_LUVALID, S_HNEXT, S_ERR, S_LATE, S_HCUR,
                    S_RUN,
                    N_SCALARS, N_COUNTERS, COUNTER_NAMES, ga_parameters)
from ...compiled.linalg import factor_columns
from .drivers import ga_advance, ga_input_jump, ga_run
from .python_driver import PythonDriver
from .report import ga_report


class GeneralizedAlpha(PythonDriver, Integrator):
    name = "generalized_alpha"

    def __init__(self, system, rho_inf=0.7, h_max=1e-3, h_min=1e-10, tol=1e-6, adaptive=False,
                 newton_tol=1e-7, max_iterations=15, jacobian="modified", refresh_rate=0.25, predictor="linear",
                 max_halvings=6, breakpoints=True):
        super().__init__(system, h_max, h_min)
        if not np.isfinite(rho_inf) or not 0.0 <= rho_inf <= 1.0:
            raise ValueError(f"rho_inf must be in [0, 1], got {rho_inf!r}")
        if not np.isfinite(tol) or tol <= 0:
            raise ValueError(f"tol must be a finite number > 0, got {tol!r}")
        if jacobian not in ("modified", "newton"):
            raise ValueError(f"jacobian must be 'modified' or 'newton', got {jacobian!r}")
        if not (isinstance(max_iterations, (int, np.integer)) and max_iterations >= 1):
            raise ValueError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
        if not (np.isfinite(newton_tol) and newton_tol > 0):
            raise ValueError(f"newton_tol must be a finite number > 0, got {newton_tol!r}")
        if not (np.isfinite(refresh_rate) and 0 < refresh_rate < 1):
            raise ValueError(f"refresh_rate must be in (0, 1), got {refresh_rate!r}")
        if predictor not in PREDICTORS:
            raise ValueError(f"predictor must be one of {sorted(PREDICTORS)}, got {predictor!r}")
        if not (isinstance(max_halvings, (int, np.integer)) and 0 <= max_halvings <= 20):
            raise ValueError(f"max_halvings must be an integer in [0, 20], got {max_halvings!r}")
        self.rho_inf = float(rho_inf)
        self.alpha_m, self.alpha_f, self.gamma, self.beta = ga_parameters(rho_inf)
        self.tol, self.adaptive = float(tol), bool(adaptive)
        self.newton_tol, self.max_iterations = float(newton_tol), int(max_iterations)
        self.jacobian, self.refresh_rate = jacobian, float(refresh_rate)
        self.predictor, self.max_halvings = predictor, int(max_halvings)
        self._opts = np.zeros(N_OPTIONS)
        self._opts[[O_AM, O_AF, O_GAMMA, O_BETA]] = self.alpha_m, self.alpha_f, self.gamma, self.beta
        self._opts[[O_HMAX, O_HMIN, O_TOL, O_NTOL, O_MAXIT]] = self.h_max, self.h_min, self.tol, self.newton_tol, \
            self.max_iterations
        self._opts[[O_NEWTON, O_REFRESH, O_ADAPTIVE, O_SCALE]] = float(jacobian == "newton"), self.refresh_rate, \
            float(self.adaptive), self.system.length_scale
        self.breakpoints = bool(breakpoints)
        self._opts[[O_PRED, O_HALVINGS, O_BREAK]] = PREDICTORS[predictor], self.max_halvings, float(self.breakpoints)
        self._cnt = np.zeros(N_COUNTERS, dtype=np.int64)
        self._model = getattr(self.system, "compiled", None)
        n = self.system.n_reduced + self.system.n_constraints
        # the Python driver's view of the mass (CSR rows) and of the band of the iteration matrix
        csr = getattr(self.system, "mass_csr", None)
        if csr is None:                 # a system given by its dense mass
            mass = np.asarray(self.system.mass, dtype=float)
            rows, cols = np.nonzero(mass)
            csr = (np.searchsorted(rows, np.arange(mass.shape[0] + 1)).astype(np.int64), cols.astype(np.int64),
                   mass[rows, cols].copy())
        kl, ku = self._model.band if self._model is not None else (n - 1, n - 1)
        pos = self._model.positions if self._model is not None else np.arange(n, dtype=np.int64)
        self._sparse = (csr[0], csr[1], csr[2], kl, ku, pos)
        # the LU factors in band storage (``compiled.linalg``)
        self._blank_lu = (np.zeros((n, factor_columns(n, kl, ku))), np.zeros(n, dtype=np.int64))

    def restart(self, state, v=None):
        new = super().restart(state, v)
        new.extra.update(abar=new.a.copy(), h_next=state.extra.get("h_next", self.h_max), lu=state.extra.get("lu"))
        if self._model is not None:
            new.extra["inputs"] = self._model.input_array()     # the inputs the accelerations hold for
        return new  # no a_prev: the predictor must not extrapolate across the jump

    def _input_jump(self, state, X):
        """An input whose value at the state's time differs from the one the state's accelerations hold for
        (``extra["inputs"]``, from the last step) jumped there: shift the accelerations in X
        (``ga_load_jump``). Called after ``model.sync()``, so the model holds the new inputs."""
        model = self._model
        old = state.extra.get("inputs")
        if old is None or not model.input_names:
            return
        ga_input_jump(model.F, model.I, model.dyn, X, state.t, old)

    # ------------------------------------------------------------ state <-> arrays
    @property
    def counters(self):
        """Steps, rejected steps, Newton iterations, factorizations, force evaluations, steps at a halved
        fixed step (``shortened``) and breakpoints landed on."""
        return {name: int(self._cnt[k]) for k, name in enumerate(COUNTER_NAMES)}

    @counters.setter
    def counters(self, values):
        self._cnt = np.zeros(N_COUNTERS, dtype=np.int64)
        for k, name in enumerate(COUNTER_NAMES):
            self._cnt[k] = values.get(name, 0)

    def _pack(self, state):
        """Fresh arrays (the kernel writes into them) holding ``state``: X = [z, v, a, lambda, abar, a_prev],
        the LU factors, and the scalars. A state this integrator made keeps its arrays (``extra["packed"]``,
        of which z, v, a, lam are views), so packing it is a few copies."""
        ex = state.extra
        packed = ex.get("packed")
        if packed is not None and state.z.base is packed[0] and state.v.base is packed[0] \
                and state.a.base is packed[0]:
            X, LU, piv, scal = packed
            scal = scal.copy()
            scal[S_T] = state.t
            return X.copy(), LU.copy(), piv.copy(), scal
        a_prev = ex.get("a_prev")
        X = np.concatenate([state.z, state.v, state.a, state.lam, ex["abar"],
                            state.a if a_prev is None else a_prev])
        lu = ex.get("lu")
        scal = np.zeros(N_SCALARS)
        scal[S_T] = state.t
        scal[S_HPREV] = ex.get("h_prev", self.h_max) or self.h_max
        scal[S_HASPREV] = float(a_prev is not None)
        scal[S_HNEXT] = ex.get("h_next", self.h_max)
        scal[S_LATE] = ex.get("fresh_starts", 0.0)
        scal[S_HCUR], scal[S_RUN] = ex.get("h_halved", 0.0), ex.get("run", 0.0)
        if lu is None:
            LU, piv = self._blank_lu[0].copy(), self._blank_lu[1].copy()
        else:
            LU, piv = lu[0].copy(), lu[1].copy()
            scal[S_LUH], scal[S_LUVALID] = lu[2], 1.0
        return X, LU, piv, scal

    def _unpack(self, X, LU, piv, scal):
        nz, m = self.system.n_reduced, self.system.n_constraints
        z, v, a = X[:nz], X[nz:2 * nz], X[2 * nz:3 * nz]
        lam, abar, a_prev = X[3 * nz:3 * nz + m], X[3 * nz + m:4 * nz + m], X[4 * nz + m:]
        extra = {"abar": abar, "lu": (LU, piv, float(scal[S_LUH])) if scal[S_LUVALID] else None,
                 "h_next": float(scal[S_HNEXT]), "fresh_starts": float(scal[S_LATE]), "packed": (X, LU, piv, scal),
                 "h_halved": float(scal[S_HCUR]), "run": float(scal[S_RUN])}
        if self._model is not None:
            extra["inputs"] = self._model.input_array()
        if scal[S_HASPREV]:
            extra["a_prev"], extra["h_prev"] = a_prev, float(scal[S_HPREV])
        return IntegratorState(float(scal[S_T]), z, v, a, lam, extra)

    def _message(self, status, scal):
        """The message of a failed advance (the native ABI's templates, ``native.abi``)."""
        info = np.zeros(N_INFO)
        ga_report(status, scal, self._opts, info)
        return format_message(info)

    # --------------------------------------------------------------- contract
    def step(self, state, h):
        if not (np.isfinite(h) and h > 0):
            return StepResult(False, f"h must be a finite number > 0, got {h!r}", state)
        return self._run(state, state.t + h, h_fixed=float(h))

    def advance(self, state, t_target):
        if not t_target >= state.t:
            return StepResult(False, f"t_target={t_target} is before the current time {state.t}", state)
        if t_target == state.t:
            return StepResult(True, "ok", state)
        return self._run(state, float(t_target))

    def advance_through(self, state, times, tables, n_outputs):
        """Advance through each of ``times`` (ascending), evaluating the ``n_outputs`` compiled outputs
        (``tables`` = (OI, OF) of ``System``) at each: (StepResult, values of shape (len(times), n_outputs),
        number of times reached). One compiled call; only for a system whose laws are all compiled (else
        None)."""
        model = self._model
        if model is None or not model.fully_compiled:
            return None
        OI, OF = tables
        times = np.ascontiguousarray(times, dtype=float)
        out = np.empty((times.size, n_outputs))
        X, LU, piv, scal = self._pack(state)
        model.sync()
        self._input_jump(state, X)
        status, reached = ga_run(model.F, model.I, model.dyn, OI, OF, X, LU, piv, scal, self._cnt, self._opts, times,
                                 out)
        if model.controllers:
            model.readback()
        new = self._unpack(X, LU, piv, scal)
        result = StepResult(True, "ok", new) if status == OK else StepResult(False, self._message(status, scal), new)
        return result, out[:reached], int(reached)

    def _run(self, state, t_target, h_fixed=0.0):
        opts = self._opts
        if h_fixed:
            opts = opts.copy()
            opts[O_HFIXED] = h_fixed
        model = self._model
        if model is not None and model.fully_compiled:
            X, LU, piv, scal = self._pack(state)
            model.sync()
            self._input_jump(state, X)
            status = ga_advance(model.F, model.I, model.dyn, X, LU, piv, scal, self._cnt, opts, t_target)
            if model.controllers:
                model.readback()
        else:
            X, LU, piv, scal = self._pack(state)
            if model is not None:
                model.sync(state.t)
                self._input_jump(state, X)
            status = self._advance_python(X, LU, piv, scal, opts, t_target)
        new = self._unpack(X, LU, piv, scal)
        if status == OK:
            return StepResult(True, "ok", new, float(scal[S_ERR]))
        return StepResult(False, self._message(status, scal), new, float(scal[S_ERR]))
