"""The stepper of the engine: Runge-Kutta tableau, stages, step-size control, dense output.

Dormand-Prince 5(4) (Dormand & Prince 1980; Hairer, Norsett & Wanner, *Solving ODEs I*,
II.5, code DOPRI5): seven stages with FSAL, the embedded 4th-order error estimate, PI
step-size control (beta = 0.04) and the 4th-order continuous extension CONTD5, stored
in the nested form

    y(theta) = r0 + theta (r1 + (1 - theta) (r2 + theta (r3 + (1 - theta) r4))),

on which events are located (:mod:`chaosmeas.sim.events`). The stages evaluate the
assembled vector field of the current phase (:func:`chaosmeas.sim.dynamics.phase_field`).

The second method, DOP853 (:mod:`chaosmeas.sim.dop853`, 8th order, 7th-order dense output
in the same nested form with eight rows), is chosen by ``IntegratorOptions.method``. The
engine's kernel takes the method as an argument that is None for DP5(4) and a
:class:`DOP853` tag otherwise (:func:`scheme`), and selects the stepper by branches numba
prunes before typing, one compiled kernel per method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from chaosmeas.errors import InputError
from chaosmeas.sim import dop853
from chaosmeas.sim.compiled import COMPILED_ONLY
from chaosmeas.sim.dynamics import phase_field

# Dormand-Prince 5(4) tableau (Dormand & Prince 1980; Hairer, Norsett & Wanner, II.5)
A21 = 1.0 / 5.0
A31, A32 = 3.0 / 40.0, 9.0 / 40.0
A41, A42, A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
A51, A52, A53, A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
A61, A62, A63 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0
A64, A65 = 49.0 / 176.0, -5103.0 / 18656.0
B1, B3, B4, B5, B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
C2, C3, C4, C5 = 0.2, 0.3, 0.8, 8.0 / 9.0
E1, E3, E4 = 71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0
E5, E6, E7 = -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0
D1, D3 = -12715105075.0 / 11282082432.0, 87487479700.0 / 32700410799.0
D4, D5 = -10690763975.0 / 1880347072.0, 701980252875.0 / 199316789632.0
D6, D7 = -1453857185.0 / 822651844.0, 69997945.0 / 29380423.0
# the same tableau as arrays for the stage loop (row 6 = B: FSAL)
DP_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [A21, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [A31, A32, 0.0, 0.0, 0.0, 0.0, 0.0],
        [A41, A42, A43, 0.0, 0.0, 0.0, 0.0],
        [A51, A52, A53, A54, 0.0, 0.0, 0.0],
        [A61, A62, A63, A64, A65, 0.0, 0.0],
        [B1, 0.0, B3, B4, B5, B6, 0.0],
    ]
)
DP_C = np.array([0.0, C2, C3, C4, C5, 1.0, 1.0])
DP_STAGES = 7
# rows of the dense output (nested form above)
DP_DENSE_ROWS = 5


# the Runge-Kutta methods of the engine, by the name the scene's [integrator] method and
# --method take
METHODS = {
    "DP54": "Dormand-Prince 5(4), 4th-order dense output (DOPRI5)",
    "DOP853": "Dormand-Prince 8(5,3), 7th-order dense output (DOP853)",
}
DEFAULT_METHOD = "DP54"


@dataclass(frozen=True)
class IntegratorOptions:
    """Tolerances, method and guards of :func:`chaosmeas.sim.engine.simulate`.

    ``method``: ``"DP54"`` (Dormand-Prince 5(4), the default) or ``"DOP853"``
    (Dormand-Prince 8(5,3)); see :data:`METHODS`. Both locate every slip and stick event
    on their dense output with the same guarantees, and every hard case of
    docs/robustness.md is tested with both. At the default rtol 1e-10 DOP853 is the
    cheaper one (benchmarks/results/bench_methods.txt): on the 11 bundled scenes, run as
    ``chaosmeas simulate`` runs them, 0.77 against 1.46 CPU s in all (no scene dearer,
    3.4-10x fewer step attempts, errors against an rtol 1e-13 reference 0.04-5x DP54's),
    on the labelled set's generators at their rtol 1e-9 2.3 against 4.2 CPU s, and on
    model A at eta = 2.1625 about twice DP54's periods per second (bench_sim.txt). DP54
    stays the default because DOP853's kernels cost more to compile, once per install,
    than they save: with DOP853 the default, a first ``simulate model_a`` from an empty
    numba cache took 34.0 s CPU and a first ``lyapunov model_a`` 115.4 s, against 27.3
    and 57.3 s with DP54 before its pruned-branch dispatch (bench_first_run, one run;
    21.1 s for the pruned DP54 simulate in another) and issue 16's 8 and 10 s, while the
    11 scenes together run 0.75 s faster. The driver selects DP54 by a
    pruned branch (its kernel is the cheaper one to compile); the labelled set pins DP54;
    the switch is :data:`DEFAULT_METHOD`.

    ``h_max`` is further limited to 1/8 of the forcing period for forced models.
    ``max_events_per_time`` caps transitions per unit of model time (chattering/Zeno
    guard); ``max_events`` optionally caps them in total. ``stiff_ratio``: a run whose
    steps collapse below (slowest period of the model) / stiff_ratio for
    ``stiff_steps`` accepted steps in a row is stopped as stiff (``math.inf`` switches
    the guard off).
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    event_tol: float = 1e-12
    h_max: float = math.inf
    max_events_per_time: float = 1e4
    max_steps: int = 10**9
    max_events: int | None = None
    stiff_ratio: float = 1e5
    stiff_steps: int = 1000
    method: str = DEFAULT_METHOD

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            choices = ", ".join(f"{name!r} ({what})" for name, what in METHODS.items())
            raise InputError(
                f"integrator method {self.method!r} is unknown; choose one of {choices}"
            )
        for key in ("rtol", "atol", "event_tol", "h_max", "max_events_per_time", "stiff_ratio"):
            value = getattr(self, key)
            if not (value > 0):
                raise InputError(f"integrator option {key} = {value!r}: must be > 0")
        for key in ("max_steps", "stiff_steps"):
            if getattr(self, key) < 1:
                raise InputError(f"integrator option {key} must be >= 1")


class Tolerances(NamedTuple):
    """:class:`IntegratorOptions` as the compiled kernel reads them."""

    rtol: float
    atol: float
    event_tol: float
    h_max: float
    max_events_per_time: float
    max_steps: np.int64
    max_events: np.int64  # -1: no cap
    stiff_h: float  # a step below this counts towards the stiffness guard (0: never)
    stiff_steps: np.int64  # that many in a row: stiff


def kernel_tolerances(
    options: IntegratorOptions, h_max: float, slowest_period: float = math.inf
) -> Tolerances:
    """The kernel's view of ``options`` with the model's step limit ``h_max`` and the
    slowest period of its motion (the time scale the stiffness guard compares with)."""
    stiff_h = slowest_period / options.stiff_ratio
    return Tolerances(
        float(options.rtol),
        float(options.atol),
        float(options.event_tol),
        float(h_max),
        float(options.max_events_per_time),
        np.int64(options.max_steps),
        np.int64(-1 if options.max_events is None else options.max_events),
        float(stiff_h) if math.isfinite(stiff_h) else 0.0,
        np.int64(options.stiff_steps),
    )


class Stepper(NamedTuple):
    """Workspace of one Runge-Kutta step: stage derivatives (rows), the stage state, the
    new state and the dense-output rows of the accepted step."""

    ks: np.ndarray  # (stages, m)
    y_stage: np.ndarray  # (m,)
    y_new: np.ndarray  # (m,)
    dense: np.ndarray  # (dense rows, m)


@njit(cache=True, error_model="numpy")
def new_stepper(m, stages, dense_rows):
    """Workspace of :class:`Stepper` for a state of m entries and a method of ``stages``
    stage rows and ``dense_rows`` dense-output rows (DP5(4): DP_STAGES, DP_DENSE_ROWS)."""
    return Stepper(np.zeros((stages, m)), np.empty(m), np.empty(m), np.zeros((dense_rows, m)))


@njit(cache=True, error_model="numpy")
def dense_value(rc, theta, out):
    """The continuous extension at theta in [0, 1]: the nested form
    r0 + theta (r1 + (1 - theta) (r2 + theta (r3 + ...))) of any number of rows, Hairer's
    CONTD5 (5 rows, DP5(4)) or CONTD8 (8 rows, DOP853), evaluated from the innermost row."""
    t1 = 1.0 - theta
    last = rc.shape[0] - 1
    for i in range(out.size):
        acc = rc[last, i]
        for r in range(last - 1, -1, -1):
            acc = rc[r, i] + (theta if r % 2 == 0 else t1) * acc
        out[i] = acc


@njit(**COMPILED_ONLY)
def linear_dense(rc, y, span):
    """Dense-output rows of the motion q(t) = q0 + p (t - t_a), p fixed over ``span``."""
    m = y.size
    for r in range(rc.shape[0]):
        for i in range(m):
            rc[r, i] = 0.0
    for i in range(m):
        rc[0, i] = y[i]
    for i in range(m // 2):
        rc[1, 2 * i] = y[2 * i + 1] * span


@njit(cache=True, error_model="numpy", inline="always")
def attempt_step(
    g, fp, fcode, v0, vs, eta, lin, drive, const, slip_dir, modes, t, h, y, ks, y_stage, y_new,
    first_stage, rtol, atol,
):  # fmt: skip
    """One Dormand-Prince 5(4) step of size h from (t, y) in the assembled phase.

    g, fp, fcode, v0, vs, eta: contacts, friction law, belt and forcing frequency of the
    :class:`~chaosmeas.sim.dynamics.KernelModel`; lin, drive, const, slip_dir: the
    :class:`~chaosmeas.sim.dynamics.Phase` operators; ks, y_stage, y_new: the
    :class:`Stepper` arrays. The arrays are passed one by one, not in their named tuples:
    a named tuple handed to a helper inside the step loop has every array in it
    reference-counted (an atomic increment and decrement each) at every step, which cost
    the engine 2.4x (see :func:`chaosmeas.sim.engine.integrate`).

    Stages ``first_stage``..6 are evaluated (stage 0 is carried over when FSAL applies);
    the last stage is f(t + h, y_new). Returns the scaled error norm (Hairer's err)."""
    m = y.size
    cos_t = 0.0
    for st in range(first_stage, DP_STAGES):
        c_st = DP_C[st]
        for i in range(m):
            acc = 0.0
            for prior in range(st):
                acc += DP_A[st, prior] * ks[prior, i]
            y_stage[i] = y[i] + h * acc
        # one cosine per stage time (stages 6 and 7 share t + h)
        if eta != 0.0 and st != 6:
            cos_t = math.cos(eta * (t + c_st * h))
        phase_field(
            g, fp, fcode, v0, vs, lin, drive, const, slip_dir, modes, cos_t, y_stage, ks, st
        )
    # the last stage was evaluated at y_new (the B row of DP5 is its A row)
    for i in range(m):
        y_new[i] = y_stage[i]
    err = 0.0
    for i in range(m):
        e = h * (
            E1 * ks[0, i]
            + E3 * ks[2, i]
            + E4 * ks[3, i]
            + E5 * ks[4, i]
            + E6 * ks[5, i]
            + E7 * ks[6, i]
        )
        scale = atol + rtol * max(abs(y[i]), abs(y_new[i]))
        err += (e / scale) ** 2
    return math.sqrt(err / m)


@njit(cache=True, error_model="numpy", inline="always")
def next_step_size(err, h, facold):
    """PI step-size control (Hairer & Wanner's DOPRI5: beta = 0.04): the next h after an
    accepted step (err <= 1) or the retry after a rejected one."""
    fac11 = err**0.17 if err > 0.0 else 0.0
    if err > 1.0:
        return h / min(5.0, fac11 / 0.9)
    fac = fac11 / facold**0.04
    fac = max(0.1, min(5.0, fac / 0.9))
    return h / fac


@njit(cache=True, error_model="numpy", inline="always")
def fill_dense(y, h, ks, y_new, rc):
    """Dense-output rows rc (CONTD5) of the accepted step from y to y_new (stages ks)."""
    for i in range(y.size):
        dy = y_new[i] - y[i]
        bspl = h * ks[0, i] - dy
        rc[0, i] = y[i]
        rc[1, i] = dy
        rc[2, i] = bspl
        rc[3, i] = dy - h * ks[6, i] - bspl
        rc[4, i] = h * (
            D1 * ks[0, i]
            + D3 * ks[2, i]
            + D4 * ks[3, i]
            + D5 * ks[4, i]
            + D6 * ks[5, i]
            + D7 * ks[6, i]
        )


# ---------------------------------------------------------------------------------------
# the method as a compile-time choice


class DOP853(NamedTuple):
    """The kernel's argument ``method`` for DOP853: its stage rows (with the dense
    output's) and FSAL row. DP5(4) is ``None`` (see :func:`scheme`)."""

    stages: np.int64
    fsal: np.int64


def scheme(method: str) -> DOP853 | None:
    """The kernels' argument ``method`` for the method named ``method`` (a key of
    :data:`METHODS`): None for DP5(4), a :class:`DOP853` tag for DOP853.

    The compiled drivers (:func:`chaosmeas.sim.engine.integrate`,
    :func:`chaosmeas.sim.tangent.integrate_tangent`) dispatch by statements
    ``if method is None: <DP5(4)> else: <DOP853>``, and numba's dead-branch pruning, which
    runs before typing, resolves ``x is None`` only for an argument typed None: the
    DP5(4) kernel is compiled without a line of DOP853's, while the DOP853 kernel also
    types DP5(4)'s branches it never runs. Measured (first ``simulate`` of model A in a
    fresh process, CPU s of the compile): DP5(4) 23.9 and DOP853 32.8 with DP5(4) the
    None, DP5(4) 35.5 and DOP853 31.0 the other way round (the overload dispatchers this
    replaced: DOP853 44.8), so DP5(4) is the None whichever method is the default. A
    ternary or an attribute read of None is not pruned: every site is an ``if`` statement
    on ``method`` itself."""
    if method == "DP54":
        return None
    if method == "DOP853":
        return DOP853(np.int64(dop853.DOP_STAGES_DENSE), np.int64(dop853.DOP_FSAL))
    raise InputError(f"integrator method {method!r} is unknown; choose one of {', '.join(METHODS)}")
