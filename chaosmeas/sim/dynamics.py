"""What the engine evaluates: forces, stick reactions and the vector field of each phase.

The motion is piecewise smooth: each contact is in one of three modes (-1 slip with
v_r < 0, 0 stick, +1 slip with v_r > 0) and each mode combination has its own smooth
vector field (Popp & Stelter 1990, eqs. 1-4). Stuck contacts hold G_j p = w_belt through
Lagrange multipliers, the reaction frictions

    lambda_S = -(G_S M^-1 G_S^T)^-1 G_S M^-1 f_free,     M p' = f_free + G_S^T lambda_S,

where f_free is every force except the stuck contacts' friction (for models A and B this
is simply p_j' = 0 and lambda_j = -f_j). The model reaches the compiled code as a
:class:`KernelModel` (a named tuple of arrays that numba compiles like a struct).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from chaosmeas.sim.compiled import COMPILED_ONLY
from chaosmeas.sim.models.friction import mu_slip
from chaosmeas.sim.models.paper import StickSlipModel

# stuck contacts are released only when the reaction exceeds the bound by this (relative)
BOUND_SLACK = 1e-12
# a start within this (relative) distance of belt speed is a start at belt speed
BELT_SPEED_MATCH = 1e-12


class KernelModel(NamedTuple):
    """A :class:`StickSlipModel` as the compiled engine sees it (n dof, k contacts).

    Per subset S of contacts (bit mask) ``sub_a[S]`` = A_S = (G_S M^-1 G_S^T)^-1 embedded
    in a k x k zero matrix, ``sub_full[S]`` = 1 when S holds every degree of freedom, and
    then ``sub_p[S]`` the fixed velocity p_S with G_S p_S = w_belt. ``unit_col[j]`` is the
    dof a unit contact row touches (-1 if the row is not a unit vector).
    """

    minv: np.ndarray  # M^-1 (n, n)
    stiffness: np.ndarray  # K (n, n)
    damping: np.ndarray  # C (n, n)
    contacts: np.ndarray  # G (k, n)
    contacts_minv: np.ndarray  # H = G M^-1 (k, n)
    normal_load: np.ndarray  # F_N per contact (k,)
    friction_offset: np.ndarray  # F_off per contact (k,)
    static_bound: np.ndarray  # mu0 F_N per contact (k,)
    friction_params: np.ndarray
    friction_code: np.int64
    v0: float
    velocity_scale: float
    forcing: np.ndarray  # u (n,), zero for autonomous models
    eta: float  # 0 for autonomous models
    forced: np.int64
    sub_a: np.ndarray  # (2^k, k, k)
    sub_full: np.ndarray  # (2^k,)
    sub_p: np.ndarray  # (2^k, n)
    unit_col: np.ndarray  # (k,)


def kernel_model(model: StickSlipModel) -> KernelModel:
    """The arrays that describe ``model`` to the compiled engine (see :class:`KernelModel`)."""
    n, k = model.n_dof, model.n_contacts
    minv = np.linalg.inv(model.mass)
    g = np.ascontiguousarray(model.contacts, dtype=np.float64)
    h = g @ minv
    w_belt = model.belt_velocity
    n_subsets = 1 << k
    sub_a = np.zeros((n_subsets, k, k))
    sub_full = np.zeros(n_subsets, dtype=np.int64)
    sub_p = np.zeros((n_subsets, n))
    for mask in range(1, n_subsets):
        rows = [j for j in range(k) if mask >> j & 1]
        gs = g[rows]
        a = np.linalg.inv(gs @ minv @ gs.T)
        sub_a[mask][np.ix_(rows, rows)] = a
        if len(rows) == n:
            sub_full[mask] = 1
            sub_p[mask] = np.linalg.solve(gs, np.full(n, w_belt))
    unit_col = np.full(k, -1, dtype=np.int64)
    for j in range(k):
        nonzero = np.flatnonzero(g[j])
        if nonzero.size == 1 and g[j, nonzero[0]] == 1.0:
            unit_col[j] = nonzero[0]
    forcing = model.forcing if model.forced else np.zeros(n)
    return KernelModel(
        minv=np.ascontiguousarray(minv),
        stiffness=np.ascontiguousarray(model.stiffness, dtype=np.float64),
        damping=np.ascontiguousarray(model.damping, dtype=np.float64),
        contacts=g,
        contacts_minv=np.ascontiguousarray(h),
        normal_load=np.ascontiguousarray(model.normal_load, dtype=np.float64),
        friction_offset=np.ascontiguousarray(model.friction_offset_force, dtype=np.float64),
        static_bound=np.ascontiguousarray(model.static_bound, dtype=np.float64),
        friction_params=np.ascontiguousarray(model.friction.params, dtype=np.float64),
        friction_code=np.int64(model.friction.code),
        v0=float(model.v0),
        velocity_scale=float(model.velocity_scale),
        forcing=np.ascontiguousarray(forcing, dtype=np.float64),
        eta=float(model.eta) if model.forced else 0.0,
        forced=np.int64(1 if model.forced else 0),
        sub_a=sub_a,
        sub_full=sub_full,
        sub_p=sub_p,
        unit_col=unit_col,
    )


@njit(cache=True, error_model="numpy", inline="always")
def stuck_mask(modes):
    """Bit mask of the stuck contacts (mode 0).

    Starts from np.int64(0), not 0: a literal 0 flowing into a call makes numba type the
    callee for Literal[int](0) first and then again for int64, compiling every kernel
    below it twice (bench_first_run: 11 s of a first run's 50 s)."""
    mask = np.int64(0)
    for j in range(modes.size):
        if modes[j] == 0:
            mask |= 1 << j
    return mask


@njit(cache=True, error_model="numpy")
def forces(mdl, t, y, modes, mask, f, z, lam):
    """f <- total generalised force, lam <- reaction friction of the stuck contacts."""
    kk, cc, g, hh = mdl.stiffness, mdl.damping, mdl.contacts, mdl.contacts_minv
    load, f_off = mdl.normal_load, mdl.friction_offset
    fp, fcode = mdl.friction_params, mdl.friction_code
    v0, vs, famp, eta, sub_a = mdl.v0, mdl.velocity_scale, mdl.forcing, mdl.eta, mdl.sub_a
    n = kk.shape[0]
    k = g.shape[0]
    drive = math.cos(eta * t) if mdl.forced == 1 else 0.0
    for i in range(n):
        acc = famp[i] * drive
        for l in range(n):
            acc -= kk[i, l] * y[2 * l] + cc[i, l] * y[2 * l + 1]
        f[i] = acc
    for j in range(k):
        # the offset -F_off belongs to f_free for stuck contacts too: lam is then the
        # full reaction friction, the quantity bounded by mu0 F_N in eq. (4)
        fj = -f_off[j]
        s = modes[j]
        if s != 0:
            w = 0.0
            for l in range(n):
                w += g[j, l] * y[2 * l + 1]
            v_r = vs * w - v0
            fj -= s * load[j] * mu_slip(fcode, fp, s * v_r)
        for l in range(n):
            f[l] += g[j, l] * fj
    for j in range(k):
        lam[j] = 0.0
    if mask == 0:
        return
    for j in range(k):
        acc = 0.0
        for l in range(n):
            acc += hh[j, l] * f[l]
        z[j] = acc
    for j in range(k):
        if mask >> j & 1:
            acc = 0.0
            for i in range(k):
                acc -= sub_a[mask, j, i] * z[i]
            lam[j] = acc
    for j in range(k):
        if lam[j] != 0.0:
            for l in range(n):
                f[l] += g[j, l] * lam[j]


@njit(cache=True, error_model="numpy")
def rhs(mdl, t, y, modes, mask, f, z, lam, dy):
    """dy <- the vector field of mode combination ``modes`` (reactions eliminated)."""
    minv = mdl.minv
    n = minv.shape[0]
    forces(mdl, t, y, modes, mask, f, z, lam)
    for i in range(n):
        acc = 0.0
        for l in range(n):
            acc += minv[i, l] * f[l]
        dy[2 * i] = y[2 * i + 1]
        dy[2 * i + 1] = acc


@njit(cache=True, error_model="numpy")
def phase_operator(mdl, modes, mask, lin, drive, const, slip_dir):
    """The vector field of one mode combination, assembled once per phase.

    Eliminating the reactions gives p' = M^-1 P f_free with the projection
    P = I - G^T A_S H (H = G M^-1), so with f_free = -K q - C p + u cos(eta t)
    - G^T F_off - sum_slipping G_j^T s_j F_N,j mu_j:

        p' = lin y + drive cos(eta t) + const + sum_j slip_dir[j] mu_j(s_j v_r,j).

    The stages of a step then cost a small matrix-vector product and one mu per slipping
    contact, instead of re-deriving the reactions at every stage.
    """
    minv, kk, cc, g, hh = mdl.minv, mdl.stiffness, mdl.damping, mdl.contacts, mdl.contacts_minv
    load, f_off, famp, sub_a, unit_col = (
        mdl.normal_load,
        mdl.friction_offset,
        mdl.forcing,
        mdl.sub_a,
        mdl.unit_col,
    )
    n = kk.shape[0]
    k = g.shape[0]
    # mp = M^-1 P, column by column: P e_c = e_c - G^T A_S H e_c
    for c in range(n):
        for i in range(n):
            acc = minv[i, c]
            for j in range(k):
                for jj in range(k):
                    a = sub_a[mask, j, jj]
                    if a != 0.0:
                        for l in range(n):
                            acc -= minv[i, l] * g[j, l] * a * hh[jj, c]
            lin[i, 2 * n + c] = acc  # scratch columns 2n..3n-1 hold mp
    for j in range(k):
        # a stuck unit contact holds its dof exactly at belt speed (no round-off drift)
        if mask >> j & 1 and unit_col[j] >= 0:
            for c in range(n):
                lin[unit_col[j], 2 * n + c] = 0.0
    for i in range(n):
        d = 0.0
        e = 0.0
        for c in range(n):
            mp = lin[i, 2 * n + c]
            d += mp * famp[c]
            for j in range(k):
                e -= mp * g[j, c] * f_off[j]
        drive[i] = d if mdl.forced == 1 else 0.0
        const[i] = e
        for j in range(k):
            w = 0.0
            if modes[j] != 0:
                for c in range(n):
                    w -= lin[i, 2 * n + c] * g[j, c]
                w *= modes[j] * load[j]
            slip_dir[j, i] = w
    for i in range(n):
        for l in range(n):
            acc_q = 0.0
            acc_p = 0.0
            for c in range(n):
                mp = lin[i, 2 * n + c]
                acc_q -= mp * kk[c, l]
                acc_p -= mp * cc[c, l]
            lin[i, 2 * l] = acc_q
            lin[i, 2 * l + 1] = acc_p


class Phase(NamedTuple):
    """The operators of the current mode combination (see :func:`phase_operator` and
    :func:`reaction_operator`), rebuilt when a mode changes; ``modes`` says for which."""

    lin: np.ndarray  # (n, 3n); columns 2n..3n-1 are scratch
    drive: np.ndarray  # (n,)
    const: np.ndarray  # (n,)
    slip_dir: np.ndarray  # (k, n)
    r_lin: np.ndarray  # (k, 2n)
    r_drive: np.ndarray  # (k,)
    r_const: np.ndarray  # (k,)
    r_slip: np.ndarray  # (k, k)
    modes: np.ndarray  # (k,) int64, 9 = not yet assembled


@njit(cache=True, error_model="numpy")
def new_phase(n, k):
    """Workspace of a :class:`Phase` for n dof and k contacts (not yet assembled)."""
    return Phase(
        np.empty((n, 3 * n)),
        np.empty(n),
        np.empty(n),
        np.empty((k, n)),
        np.empty((k, 2 * n)),
        np.empty(k),
        np.empty(k),
        np.empty((k, k)),
        np.full(k, 9, dtype=np.int64),
    )


@njit(cache=True, error_model="numpy", inline="always")
def phase_stale(built_for, modes):
    """Whether a :class:`Phase` built for the modes ``built_for`` (its ``modes``) must be
    reassembled for ``modes``."""
    for j in range(modes.size):
        if built_for[j] != modes[j]:
            return True
    return False


@njit(cache=True, error_model="numpy")
def update_phase(mdl, phase, modes, mask, partial_stick):
    """Reassemble ``phase`` for ``modes`` (stuck mask ``mask``). The reaction operator is
    only read by the stick-release search of a phase in which stuck contacts leave a
    degree of freedom free: with ``partial_stick`` None (see
    :func:`chaosmeas.sim.engine.integrate`) it is neither built nor compiled."""
    phase_operator(mdl, modes, mask, phase.lin, phase.drive, phase.const, phase.slip_dir)
    if partial_stick is not None:
        reaction_operator(mdl, modes, mask, phase.r_lin, phase.r_drive, phase.r_const, phase.r_slip)
    for j in range(modes.size):
        phase.modes[j] = modes[j]


@njit(cache=True, error_model="numpy", inline="always")
def phase_field(g, fp, fcode, v0, vs, lin, drive, const, slip_dir, modes, cos_t, y, out, row):
    """out[row] <- the vector field of the assembled phase at y (forcing cos(eta t) given):
    g = contacts, fp/fcode/v0/vs the friction law and belt of the :class:`KernelModel`,
    lin/drive/const/slip_dir the :class:`Phase` operators.

    Inlined into the stage loop and given the arrays themselves, not the named tuples:
    with n = 1 or 2 each call, and each array taken from a tuple inside the loop, counts
    references, which costs several times the arithmetic."""
    n = g.shape[1]
    k = g.shape[0]
    m = 2 * n
    for i in range(n):
        acc = const[i] + drive[i] * cos_t
        for l in range(m):
            acc += lin[i, l] * y[l]
        out[row, 2 * i + 1] = acc
    for j in range(k):
        s_j = modes[j]
        if s_j == 0:
            continue
        # the contact's velocity G_j p, started from its first term rather than 0.0 + it:
        # one addition less in the chain from a stage's state to its derivative, which
        # bounds the speed of the stages (the same value: mu sees sgn * (vs w - v0), in
        # which w = -0.0 and +0.0 give the same mu)
        w = g[j, 0] * y[1]
        for l in range(1, n):
            w += g[j, l] * y[2 * l + 1]
        mu = mu_slip(fcode, fp, s_j * (vs * w - v0))
        for i in range(n):
            out[row, 2 * i + 1] += slip_dir[j, i] * mu
    for i in range(n):
        out[row, 2 * i] = y[2 * i + 1]


@njit(cache=True, error_model="numpy")
def reaction_operator(mdl, modes, mask, r_lin, r_drive, r_const, r_slip):
    """The stuck contacts' reactions lambda = -A_S H f_free of one mode combination as

        lambda = r_lin y + r_drive cos(eta t) + r_const + sum_j r_slip[:, j] mu_j,

    assembled once per phase (rows of contacts not stuck are 0): the stuck contacts'
    event functions bound - |lambda| along a step are bounded and located on it
    (:func:`chaosmeas.sim.events.first_stuck_release`)."""
    kk, cc, g, hh = mdl.stiffness, mdl.damping, mdl.contacts, mdl.contacts_minv
    load, f_off, famp, sub_a = mdl.normal_load, mdl.friction_offset, mdl.forcing, mdl.sub_a
    forced = mdl.forced
    n = kk.shape[0]
    k = g.shape[0]
    for j in range(k):
        for l in range(2 * n):
            r_lin[j, l] = 0.0
        r_drive[j] = 0.0
        r_const[j] = 0.0
        for jj in range(k):
            r_slip[j, jj] = 0.0
        if not (mask >> j & 1):
            continue
        for i in range(k):
            a = sub_a[mask, j, i]
            if a == 0.0:
                continue
            for c in range(n):
                ah = a * hh[i, c]
                for l in range(n):
                    r_lin[j, 2 * l] += ah * kk[c, l]
                    r_lin[j, 2 * l + 1] += ah * cc[c, l]
                if forced == 1:
                    r_drive[j] -= ah * famp[c]
                for jj in range(k):
                    r_const[j] += ah * g[jj, c] * f_off[jj]
                    if modes[jj] != 0:
                        r_slip[j, jj] += ah * g[jj, c] * modes[jj] * load[jj]


@njit(**COMPILED_ONLY)
def snap(mdl, y, modes, r, u):
    """Put the velocities back onto the stick constraints G_S p = w_belt (least M-norm)."""
    minv, g, sub_a, unit_col = mdl.minv, mdl.contacts, mdl.sub_a, mdl.unit_col
    mask = stuck_mask(modes)
    if mask == 0:
        return
    n = minv.shape[0]
    k = g.shape[0]
    w_belt = mdl.v0 / mdl.velocity_scale
    for j in range(k):
        r[j] = 0.0
        if mask >> j & 1:
            acc = w_belt
            for l in range(n):
                acc -= g[j, l] * y[2 * l + 1]
            r[j] = acc
    for j in range(k):
        acc = 0.0
        for i in range(k):
            acc += sub_a[mask, j, i] * r[i]
        u[j] = acc
    for i in range(n):
        acc = 0.0
        for l in range(n):
            for j in range(k):
                acc += minv[i, l] * g[j, l] * u[j]
        y[2 * i + 1] += acc
    # exact for the unit contact rows of the paper's models (round-off of A_S M^-1 aside)
    for j in range(k):
        if mask >> j & 1 and unit_col[j] >= 0:
            y[2 * unit_col[j] + 1] = w_belt


@njit(**COMPILED_ONLY)
def resolve(mdl, t, y, modes, f, z, lam):
    """Release stuck contacts whose reaction exceeds the static bound (eq. 4), worst first."""
    bound = mdl.static_bound
    k = modes.size
    for _ in range(k + 1):
        mask = stuck_mask(modes)
        if mask == 0:
            return
        forces(mdl, t, y, modes, mask, f, z, lam)
        worst = -1
        worst_excess = 0.0
        for j in range(k):
            if modes[j] == 0:
                excess = abs(lam[j]) - bound[j] * (1.0 + BOUND_SLACK)
                if excess > worst_excess:
                    worst_excess = excess
                    worst = j
        if worst < 0:
            return
        modes[worst] = -1 if lam[worst] > 0.0 else 1


@njit(cache=True, error_model="numpy")
def decide_initial_modes(mdl, t, y, modes):
    """Consistent modes at the start: contacts at belt speed stick if the static bound
    (eq. 4) holds their reaction, else slip the way the reaction pushes them."""
    g = mdl.contacts
    n = g.shape[1]
    k = g.shape[0]
    f = np.empty(n)
    z = np.empty(k)
    lam = np.empty(k)
    r = np.empty(k)
    u = np.empty(k)
    w_belt = mdl.v0 / mdl.velocity_scale
    for j in range(k):
        w = 0.0
        for l in range(n):
            w += g[j, l] * y[2 * l + 1]
        d = w - w_belt
        if abs(d) <= BELT_SPEED_MATCH * max(1.0, abs(w_belt)):
            modes[j] = 0
        else:
            modes[j] = 1 if d > 0.0 else -1
    snap(mdl, y, modes, r, u)
    resolve(mdl, t, y, modes, f, z, lam)


def contact_reactions(model: StickSlipModel, t: float, y, modes) -> np.ndarray:
    """Reaction frictions lambda_j of the stuck contacts (mode 0) at (t, y); 0 elsewhere.

    With ``model.friction_offset`` these are the full friction forces F_R(v_r = 0) of
    eq. (3), to be compared with the static bound mu0 F_N of eq. (4).
    """
    mdl = kernel_model(model)
    modes = np.asarray(modes, dtype=np.int64)
    y = np.asarray(y, dtype=np.float64)
    f = np.empty(model.n_dof)
    z = np.empty(model.n_contacts)
    lam = np.empty(model.n_contacts)
    forces(mdl, float(t), y, modes, stuck_mask(modes), f, z, lam)
    return lam


def contact_slip_velocity(model: StickSlipModel, y) -> np.ndarray:
    """v_r = velocity_scale * G p - v0 per contact (m/s) for states y (..., n_state)."""
    y = np.asarray(y, dtype=np.float64)
    p = y[..., 1::2]
    return model.velocity_scale * (p @ model.contacts.T) - model.v0
