"""Variational equations of the stick-slip models: Jacobians per mode, saltation matrices.

Between transitions the motion is smooth and a perturbation dy obeys dy' = J dy, with J
the Jacobian of the current mode combination's vector field. For the linear structures
of :mod:`chaosmeas.sim.models.paper`,

    q' = p,    p' = Pi_S M^-1 f_free(t, q, p),    Pi_S = I - M^-1 G_S^T A_S G_S,

where S is the stuck set, A_S = (G_S M^-1 G_S^T)^-1 and Pi_S the M-orthogonal projection
onto the stick constraints G_S dp = 0 (Lagrange multipliers of the engine). So

    d p'/d q = -Pi_S M^-1 K,
    d p'/d p =  Pi_S M^-1 (-C - sum_{slipping j} F_N,j omega mu'(|v_r,j|) G_j^T G_j),

the last term being d F_R/d v_r of eq. (2) along each slipping contact (for law II's falling
characteristic mu' < 0: negative damping, the source of self-excitation).

At a transition on the switching surface h(t, y) = 0 the perturbation jumps by the
saltation matrix (Mueller 1995; Leine & Nijmeijer 2004, eq. 7.23)

    S = I + (f+ - f-) n^T / (n^T f- + dh/dt),     n = grad_y h,

with f-/f+ the vector fields just before/after. Surfaces: v_r,j = 0 for a slipping contact
(h = s_j (G_j p - w_belt), no explicit time) and |lambda_j(t, y)| = mu0 F_N,j for a stuck
one, whose reaction lambda_j depends on time through the forcing (dh/dt != 0). When a
contact sticks, f+ satisfies n^T f+ = 0, hence n^T S = 0: S is singular and projects the
perturbation onto the constraint. That direction is lost for good (Lyapunov exponent minus
infinity), which is why after a stick model A's state is fixed by the forcing phase alone.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from chaosmeas.errors import InputError
from chaosmeas.sim.dynamics import kernel_model, rhs, snap, stuck_mask
from chaosmeas.sim.events import event_functions
from chaosmeas.sim.models.friction import dmu_slip
from chaosmeas.sim.models.paper import StickSlipModel


@njit(cache=True)
def workspace(n_dof, n_contacts):
    """Scratch arrays for the compiled functions below (allocated once per run)."""
    n, k = n_dof, n_contacts
    m = 2 * n
    return (
        np.empty(n),  # 0 f: generalised forces
        np.empty(k),  # 1 z
        np.empty(k),  # 2 lam
        np.empty((n, n)),  # 3 d f_free / d p
        np.empty((n, n)),  # 4 Pi_S M^-1
        np.empty(m),  # 5 f- (vector field before)
        np.empty(m),  # 6 f+ (vector field after)
        np.empty(m),  # 7 n (surface normal)
        np.empty(k),  # 8 event functions
        np.empty(k),  # 9 r (snap)
        np.empty(k),  # 10 u (snap)
        np.empty(m),  # 11 y scratch
    )


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def damping_jacobian(mdl, y, modes, dfdp):
    """dfdp <- d f_free / d p = -C - sum over slipping contacts F_N omega mu' G_j^T G_j."""
    cc, g, load = mdl.damping, mdl.contacts, mdl.normal_load
    fp, fcode, v0, vs = mdl.friction_params, mdl.friction_code, mdl.v0, mdl.velocity_scale
    n = cc.shape[0]
    for i in range(n):
        for l in range(n):
            dfdp[i, l] = -cc[i, l]
    for j in range(g.shape[0]):
        s = modes[j]
        if s == 0:
            continue
        w = 0.0
        for l in range(n):
            w += g[j, l] * y[2 * l + 1]
        v_r = vs * w - v0
        # F_R = -s F_N mu(s v_r): d F_R / d p = -F_N vs mu'(s v_r) G_j (s^2 = 1)
        coeff = load[j] * vs * dmu_slip(fcode, fp, s * v_r)
        for i in range(n):
            for l in range(n):
                dfdp[i, l] -= coeff * g[j, i] * g[j, l]


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def projected_inverse_mass(mdl, mask, pm):
    """pm <- Pi_S M^-1 = M^-1 - M^-1 G^T A_S G M^-1 (A_S zero outside the stuck set)."""
    minv, g, hh, sub_a = mdl.minv, mdl.contacts, mdl.contacts_minv, mdl.sub_a
    n = minv.shape[0]
    k = g.shape[0]
    for i in range(n):
        for l in range(n):
            acc = minv[i, l]
            if mask != 0:
                # (M^-1 G^T)_{i a} A_{a b} H_{b l}, H = G M^-1
                for a in range(k):
                    if not (mask >> a & 1):
                        continue
                    hia = hh[a, i]  # M^-1 symmetric: (M^-1 G^T)_{i a} = H_{a i}
                    for b in range(k):
                        acc -= hia * sub_a[mask, a, b] * hh[b, l]
            pm[i, l] = acc


@njit(cache=True)
def jacobian_at(mdl, y, modes, work, jac):
    """jac <- Jacobian of the vector field of the mode combination ``modes`` at y."""
    kk = mdl.stiffness
    n = kk.shape[0]
    dfdp, pm = work[3], work[4]
    mask = stuck_mask(modes)
    damping_jacobian(mdl, y, modes, dfdp)
    projected_inverse_mass(mdl, mask, pm)
    for r in range(2 * n):
        for c in range(2 * n):
            jac[r, c] = 0.0
    for i in range(n):
        jac[2 * i, 2 * i + 1] = 1.0
        for l in range(n):
            aq = 0.0
            ap = 0.0
            for a in range(n):
                aq -= pm[i, a] * kk[a, l]
                ap += pm[i, a] * dfdp[a, l]
            jac[2 * i + 1, 2 * l] = aq
            jac[2 * i + 1, 2 * l + 1] = ap


@njit(cache=True)
def flow(mdl, t, y, modes, work, out):
    rhs(mdl, t, y, modes, stuck_mask(modes), work[0], work[1], work[2], out)


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def reaction_gradient(mdl, t, y, modes, j, work, grad):
    """grad <- d lambda_j / d y of stuck contact j; returns (lambda_j, d lambda_j / d t).

    lambda_S = -A_S H f_free(t, y), so d lambda_j = -sum_b A_jb H_b. d f_free, with
    d f_free/d q = -K, d f_free/d p from :func:`damping_jacobian` and
    d f_free/d t = -famp eta sin(eta t) from the forcing.
    """
    kk, hh, famp, eta, sub_a = mdl.stiffness, mdl.contacts_minv, mdl.forcing, mdl.eta, mdl.sub_a
    forced = mdl.forced
    n = kk.shape[0]
    k = hh.shape[0]
    dfdp = work[3]
    mask = stuck_mask(modes)
    rhs(mdl, t, y, modes, mask, work[0], work[1], work[2], work[11])
    lam_j = work[2][j]
    damping_jacobian(mdl, y, modes, dfdp)
    for i in range(2 * n):
        grad[i] = 0.0
    dldt = 0.0
    drive_rate = -eta * math.sin(eta * t) if forced == 1 else 0.0
    for b in range(k):
        a_jb = sub_a[mask, j, b]
        if a_jb == 0.0:
            continue
        for l in range(n):
            hbl = hh[b, l]
            dldt -= a_jb * hbl * famp[l] * drive_rate
            for c in range(n):
                grad[2 * c] += a_jb * hbl * kk[l, c]
                grad[2 * c + 1] -= a_jb * hbl * dfdp[l, c]
    return lam_j, dldt


@njit(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
def trigger_contact(mdl, t, y_minus, before, after, work):
    """The contact whose switching surface was crossed: among the contacts that changed
    mode, the one whose event function (old modes) is closest to zero; others were
    pushed over by the change (released by the new reaction balance)."""
    out = work[8]
    event_functions(mdl, t, y_minus, before, stuck_mask(before), work[0], work[1], work[2], out)
    best = -1
    best_val = np.inf
    for j in range(before.size):
        if before[j] != after[j] and abs(out[j]) < best_val:
            best_val = abs(out[j])
            best = j
    return best


@njit(cache=True)
def saltation(mdl, t, y_minus, before, y_plus, after, work, sal):
    """sal <- S = I + (f+ - f-) n^T / (n^T f- + dh/dt) for the transition before -> after
    at time t (y_minus on the surface, y_plus after the snap). Returns the trigger contact
    (-1 if no mode changed: S = I)."""
    g = mdl.contacts
    n = g.shape[1]
    m = 2 * n
    f_minus, f_plus, normal = work[5], work[6], work[7]
    for r in range(m):
        for c in range(m):
            sal[r, c] = 1.0 if r == c else 0.0
    j = trigger_contact(mdl, t, y_minus, before, after, work)
    if j < 0:
        return -1
    dhdt = 0.0
    if before[j] != 0:
        s = before[j]
        for i in range(m):
            normal[i] = 0.0
        for l in range(n):
            normal[2 * l + 1] = s * g[j, l]
    else:
        lam_j, dldt = reaction_gradient(mdl, t, y_minus, before, j, work, normal)
        sign = 1.0 if lam_j > 0.0 else -1.0
        for i in range(m):
            normal[i] *= -sign
        dhdt = -sign * dldt
    flow(mdl, t, y_minus, before, work, f_minus)
    flow(mdl, t, y_plus, after, work, f_plus)
    denominator = dhdt
    for i in range(m):
        denominator += normal[i] * f_minus[i]
    if denominator == 0.0:
        # a grazing crossing: the transversality that S needs fails
        return -2
    for r in range(m):
        jump = (f_plus[r] - f_minus[r]) / denominator
        for c in range(m):
            sal[r, c] += jump * normal[c]
    return j


@njit(cache=True)
def post_event_state(mdl, y_minus, after, work, y_plus):
    """y_plus <- y_minus snapped onto the stick constraints of ``after``."""
    for i in range(y_minus.size):
        y_plus[i] = y_minus[i]
    snap(mdl, y_plus, after, work[9], work[10])


# ---------------------------------------------------------------------------------------
# Python face (tests, diagnostics)


def _modes(model: StickSlipModel, modes) -> np.ndarray:
    modes = np.asarray(modes, dtype=np.int64).ravel()
    if modes.size != model.n_contacts or np.any(np.abs(modes) > 1):
        raise InputError(
            f"modes must be {model.n_contacts} values in {{-1, 0, 1}} (slip <0, stick, slip >0)"
        )
    return modes


def _state(model: StickSlipModel, y) -> np.ndarray:
    y = np.asarray(y, dtype=np.float64).ravel()
    if y.size != model.n_state:
        raise InputError(f"state must have {model.n_state} entries {model.state_names}")
    return y


def jacobian(model: StickSlipModel, y, modes) -> np.ndarray:
    """Jacobian d f / d y of the vector field of mode combination ``modes`` at state y.

    Contacts in mode 0 are held on their stick constraint (projected equations); slipping
    contacts contribute d F_R / d v_r of eq. (2). Time enters only the forcing, which is
    additive, so J does not depend on t.
    """
    y, modes = _state(model, y), _modes(model, modes)
    jac = np.empty((model.n_state, model.n_state))
    jacobian_at(kernel_model(model), y, modes, workspace(model.n_dof, model.n_contacts), jac)
    return jac


def vector_field(model: StickSlipModel, t: float, y, modes) -> np.ndarray:
    """The engine's vector field f(t, y) of mode combination ``modes``."""
    y, modes = _state(model, y), _modes(model, modes)
    out = np.empty(model.n_state)
    flow(kernel_model(model), float(t), y, modes, workspace(model.n_dof, model.n_contacts), out)
    return out


def saltation_matrix(model: StickSlipModel, t: float, y_minus, modes_before, modes_after):
    """Saltation matrix of the transition modes_before -> modes_after at (t, y_minus).

    ``y_minus`` is the state on the switching surface (before any snap onto a stick
    constraint). Raises InputError for a grazing (non-transversal) crossing.
    """
    y_minus = _state(model, y_minus)
    before, after = _modes(model, modes_before), _modes(model, modes_after)
    mdl = kernel_model(model)
    work = workspace(model.n_dof, model.n_contacts)
    y_plus = np.empty(model.n_state)
    post_event_state(mdl, y_minus, after, work, y_plus)
    sal = np.empty((model.n_state, model.n_state))
    if saltation(mdl, float(t), y_minus, before, y_plus, after, work, sal) == -2:
        raise InputError(
            "grazing transition: the vector field is tangent to the switching surface "
            "there, so no saltation matrix exists; pick a transversal crossing"
        )
    return sal


__all__ = [
    "damping_jacobian",
    "flow",
    "jacobian",
    "jacobian_at",
    "post_event_state",
    "projected_inverse_mass",
    "reaction_gradient",
    "saltation",
    "saltation_matrix",
    "trigger_contact",
    "vector_field",
    "workspace",
]
