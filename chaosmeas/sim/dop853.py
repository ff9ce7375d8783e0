"""The Dormand-Prince 8(5,3) stepper DOP853 and its 7th-order continuous extension.

Hairer, Norsett & Wanner, *Solving ODEs I*, sec. II.5 and the code DOP853 (Dormand &
Prince 1980, Prince & Dormand 1981; coefficients as in scipy's
``scipy/integrate/_ivp/dop853_coefficients.py``): twelve stages of an 8th-order method,
its error estimated by the 5th-order and 3rd-order embedded differences combined as in
DOP853,

    err = |h| E5^2 / sqrt(m (E5^2 + 0.01 E3^2)),   E_q^2 = sum_i (sum_s e_q,s k_s,i / sc_i)^2,

with sc_i = atol + rtol max(|y_i|, |y_new,i|); the step-size control of DOP853 (err^(1/8),
safety 0.9, h growing at most 6x and shrinking at most 3x per step, beta = 0) limited by
Gustafsson's predictive controller (:func:`next_step_size`); and on an
accepted step the 7th-order dense output (the last stage f(t + h, y_new), which is also the
next step's first, and three extra stages), stored in the nested form of Hairer's CONTD8

    y(theta) = r0 + theta (r1 + (1 - theta) (r2 + theta (r3 + (1 - theta) (r4
               + theta (r5 + (1 - theta) (r6 + theta r7)))))),

the same pattern as the 4th-order form of DP5(4) (:mod:`chaosmeas.sim.integrator`) with
three more rows, so one :func:`~chaosmeas.sim.integrator.dense_value` evaluates both.

The forcing cos(eta t) of the stages is cos(eta t + eta c h) from one cosine and sine of
eta t per step (:func:`shifted_cos`). The functions take the arrays one by one, like
DP5(4)'s, for the reason given in :func:`chaosmeas.sim.integrator.attempt_step`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from chaosmeas.sim.dynamics import phase_field

# stages of the step (the 13th, f(t + h, y_new), is evaluated on acceptance: FSAL) and of
# the dense output (three more); dense-output rows of the nested form above
DOP_STAGES = 12
DOP_FSAL = 12
DOP_STAGES_DENSE = 16
DOP_DENSE_ROWS = 8

# nodes c, tableau A (row 12 = the weights b of the 8th-order solution, rows 13-15 the
# extra stages of the dense output), error weights e5 and e3 (of stages 0..11) and the
# dense-output weights d (rows r4..r7, of stages 0..15)
DOP_C = np.array(
    [
        0.0,
        0.05260015195876773,
        0.0789002279381516,
        0.1183503419072274,
        0.2816496580927726,
        0.3333333333333333,
        0.25,
        0.3076923076923077,
        0.6512820512820513,
        0.6,
        0.8571428571428571,
        1.0,
        1.0,
        0.1,
        0.2,
        0.7777777777777778,
    ]
)
DOP_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [
            0.05260015195876773,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.0197250569845379,
            0.0591751709536137,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.02958758547680685,
            0.0,
            0.08876275643042054,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.2413651341592667,
            0.0,
            -0.8845494793282861,
            0.924834003261792,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.037037037037037035,
            0.0,
            0.0,
            0.17082860872947386,
            0.12546768756682242,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.037109375,
            0.0,
            0.0,
            0.17025221101954405,
            0.06021653898045596,
            -0.017578125,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.03709200011850479,
            0.0,
            0.0,
            0.17038392571223998,
            0.10726203044637328,
            -0.015319437748624402,
            0.008273789163814023,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.6241109587160757,
            0.0,
            0.0,
            -3.3608926294469414,
            -0.868219346841726,
            27.59209969944671,
            20.154067550477894,
            -43.48988418106996,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.47766253643826434,
            0.0,
            0.0,
            -2.4881146199716677,
            -0.590290826836843,
            21.230051448181193,
            15.279233632882423,
            -33.28821096898486,
            -0.020331201708508627,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            -0.9371424300859873,
            0.0,
            0.0,
            5.186372428844064,
            1.0914373489967295,
            -8.149787010746927,
            -18.52006565999696,
            22.739487099350505,
            2.4936055526796523,
            -3.0467644718982196,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            2.273310147516538,
            0.0,
            0.0,
            -10.53449546673725,
            -2.0008720582248625,
            -17.9589318631188,
            27.94888452941996,
            -2.8589982771350235,
            -8.87285693353063,
            12.360567175794303,
            0.6433927460157636,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.054293734116568765,
            0.0,
            0.0,
            0.0,
            0.0,
            4.450312892752409,
            1.8915178993145003,
            -5.801203960010585,
            0.3111643669578199,
            -0.1521609496625161,
            0.20136540080403034,
            0.04471061572777259,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.056167502283047954,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.25350021021662483,
            -0.2462390374708025,
            -0.12419142326381637,
            0.15329179827876568,
            0.00820105229563469,
            0.007567897660545699,
            -0.008298,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.03183464816350214,
            0.0,
            0.0,
            0.0,
            0.0,
            0.028300909672366776,
            0.053541988307438566,
            -0.05492374857139099,
            0.0,
            0.0,
            -0.00010834732869724932,
            0.0003825710908356584,
            -0.00034046500868740456,
            0.1413124436746325,
            0.0,
            0.0,
        ],
        [
            -0.42889630158379194,
            0.0,
            0.0,
            0.0,
            0.0,
            -4.697621415361164,
            7.683421196062599,
            4.06898981839711,
            0.3567271874552811,
            0.0,
            0.0,
            0.0,
            -0.0013990241651590145,
            2.9475147891527724,
            -9.15095847217987,
            0.0,
        ],
    ]
)
DOP_E5 = np.array(
    [
        0.01312004499419488,
        0.0,
        0.0,
        0.0,
        0.0,
        -1.2251564463762044,
        -0.4957589496572502,
        1.6643771824549864,
        -0.35032884874997366,
        0.3341791187130175,
        0.08192320648511571,
        -0.022355307863886294,
    ]
)
DOP_E3 = np.array(
    [
        -0.18980075407240762,
        0.0,
        0.0,
        0.0,
        0.0,
        4.450312892752409,
        1.8915178993145003,
        -5.801203960010585,
        -0.4226823213237919,
        -0.1521609496625161,
        0.20136540080403034,
        0.02265179219836082,
    ]
)
DOP_D = np.array(
    [
        [
            -8.428938276109013,
            0.0,
            0.0,
            0.0,
            0.0,
            0.5667149535193777,
            -3.0689499459498917,
            2.38466765651207,
            2.117034582445028,
            -0.871391583777973,
            2.2404374302607883,
            0.6315787787694688,
            -0.08899033645133331,
            18.148505520854727,
            -9.194632392478356,
            -4.436036387594894,
        ],
        [
            10.427508642579134,
            0.0,
            0.0,
            0.0,
            0.0,
            242.28349177525817,
            165.20045171727028,
            -374.5467547226902,
            -22.113666853125306,
            7.733432668472264,
            -30.674084731089398,
            -9.332130526430229,
            15.697238121770845,
            -31.139403219565178,
            -9.35292435884448,
            35.81684148639408,
        ],
        [
            19.985053242002433,
            0.0,
            0.0,
            0.0,
            0.0,
            -387.0373087493518,
            -189.17813819516758,
            527.8081592054236,
            -11.57390253995963,
            6.8812326946963,
            -1.0006050966910838,
            0.7777137798053443,
            -2.778205752353508,
            -60.19669523126412,
            84.32040550667716,
            11.99229113618279,
        ],
        [
            -25.69393346270375,
            0.0,
            0.0,
            0.0,
            0.0,
            -154.18974869023643,
            -231.5293791760455,
            357.6391179106141,
            93.40532418362432,
            -37.45832313645163,
            104.0996495089623,
            29.8402934266605,
            -43.53345659001114,
            96.32455395918828,
            -39.17726167561544,
            -149.72683625798564,
        ],
    ]
)

DOP_B = DOP_A[DOP_FSAL, :DOP_STAGES].copy()

# the stages that the solution and the error estimates (DOP_USED) and the dense output
# (DOP_USED_DENSE) weigh: stages 1..4 enter only the next few stages. The sums run over
# these only, in the same order, so they have the full sums' values (a term 0 * k adds
# nothing): 8 of 12 products per entry for y_new and each error, 12 of 16 per dense row
DOP_USED = np.flatnonzero(DOP_B)
DOP_USED_DENSE = np.flatnonzero(np.any(DOP_D != 0.0, axis=0))

# step-size control of DOP853: fac1 = 0.333, fac2 = 6.0, safe = 0.9, beta = 0
FAC_SHRINK = 1.0 / 0.333  # h_new >= h / FAC_SHRINK after an accepted step
FAC_GROW = 1.0 / 6.0  # h_new <= h / FAC_GROW
SAFETY = 0.9

# cos and sin of an angle |x| <= SHIFT_MAX by their Taylor series to x^18 and x^19:
# the first omitted terms are below 0.8^20 / 20! < 5e-21 and 0.8^21 / 21! < 2e-22
SHIFT_MAX = 0.8
_COS_TAYLOR = np.array([(-1.0) ** j / math.factorial(2 * j) for j in range(10)])
_SIN_TAYLOR = np.array([(-1.0) ** j / math.factorial(2 * j + 1) for j in range(10)])


@njit(cache=True, error_model="numpy", inline="always")
def shifted_cos(cos_a, sin_a, a, x):
    """cos(a + x) from cos a and sin a (the step's start) for the shift x = eta c h of a
    stage: cos a cos x - sin a sin x with the short series above for |x| <= SHIFT_MAX
    (every stage of a forced model, whose step is at most an eighth of the forcing
    period: |x| <= pi / 4); math.cos(a + x) for larger shifts. A step then takes one libm
    cosine and sine instead of a cosine per stage (model A, one attempted step: 446 ->
    411 ns, 330 ns with Estrin's scheme below), and the stage times lose nothing to the
    rounding of t + c h, which the former cos(eta (t + c h)) took at |t| ~ 1e5 (about
    1e-11; here at most 3.3e-16 from the exact value, checked with mpmath)."""
    if abs(x) > SHIFT_MAX:
        return math.cos(a + x)
    # both series are polynomials of degree 9 in z = x^2, evaluated by Estrin's scheme
    # (pairs, then powers z^2, z^4, z^8): a dependency chain of 5 products instead of
    # Horner's 10 multiply-adds, in the stages' critical path
    z = x * x
    z2 = z * z
    z4 = z2 * z2
    c = _estrin9(_COS_TAYLOR, z, z2, z4)
    sn = _estrin9(_SIN_TAYLOR, z, z2, z4)
    return cos_a * c - sin_a * (sn * x)


@njit(cache=True, error_model="numpy", inline="always")
def _estrin9(a, z, z2, z4):
    """sum_j a[j] z^j for j = 0..9 (Estrin's scheme; z2 = z^2, z4 = z^4)."""
    low = (a[0] + a[1] * z) + (a[2] + a[3] * z) * z2
    high = (a[4] + a[5] * z) + (a[6] + a[7] * z) * z2
    return (low + high * z4) + (a[8] + a[9] * z) * (z4 * z4)


@njit(cache=True, error_model="numpy", inline="always")
def _stage(g, fp, fcode, v0, vs, eta, lin, drive, const, slip_dir, modes, t, h, y, ks,
           y_stage, st, cos_a, sin_a):  # fmt: skip
    """ks[st] <- f(t + c_st h, y + h sum_{s < st} a_st,s ks[s]): stage ``st`` of the
    tableau (the step's stages and the dense output's extra ones alike); cos_a, sin_a:
    cos and sin of eta t (:func:`shifted_cos`)."""
    for i in range(y.size):
        acc = 0.0
        for prior in range(st):
            acc += DOP_A[st, prior] * ks[prior, i]
        y_stage[i] = y[i] + h * acc
    cos_t = shifted_cos(cos_a, sin_a, eta * t, eta * (DOP_C[st] * h)) if eta != 0.0 else 0.0
    phase_field(g, fp, fcode, v0, vs, lin, drive, const, slip_dir, modes, cos_t, y_stage, ks, st)


@njit(cache=True, error_model="numpy", inline="always")
def forcing_phase(eta, t):
    """(cos eta t, sin eta t) at a step's start, the pair :func:`shifted_cos` shifts to
    every stage time; (1, 0) for an autonomous model (eta = 0: no forcing to shift)."""
    if eta == 0.0:
        return 1.0, 0.0
    return math.cos(eta * t), math.sin(eta * t)


@njit(cache=True, error_model="numpy", inline="always")
def attempt_step_at(
    g, fp, fcode, v0, vs, eta, lin, drive, const, slip_dir, modes, t, h, y, ks, y_stage, y_new,
    first_stage, rtol, atol, cos_a, sin_a,
):  # fmt: skip
    """One DOP853 step of size h from (t, y) in the assembled phase (arguments as in
    :func:`chaosmeas.sim.integrator.attempt_step`; ks has DOP_STAGES_DENSE rows), with
    (cos_a, sin_a) = :func:`forcing_phase` (eta, t): the drivers take the pair once per step
    start for the attempts from it and the dense output (:func:`fill_dense_at`), instead of
    a cosine and sine in each (a rejected attempt restarts from the same t).

    Stages ``first_stage``..11 are evaluated (stage 0 is carried over when FSAL applies),
    y_new = y + h sum_s b_s k_s. Returns the scaled error norm of DOP853 (module docstring).
    """
    m = y.size
    for st in range(first_stage, DOP_STAGES):
        _stage(g, fp, fcode, v0, vs, eta, lin, drive, const, slip_dir, modes, t, h, y, ks,
               y_stage, st, cos_a, sin_a)  # fmt: skip
    err5 = 0.0
    err3 = 0.0
    for i in range(m):
        acc = 0.0
        e5 = 0.0
        e3 = 0.0
        for s in DOP_USED:
            acc += DOP_B[s] * ks[s, i]
            e5 += DOP_E5[s] * ks[s, i]
            e3 += DOP_E3[s] * ks[s, i]
        y_new[i] = y[i] + h * acc
        scale = atol + rtol * max(abs(y[i]), abs(y_new[i]))
        err5 += (e5 / scale) ** 2
        err3 += (e3 / scale) ** 2
    if err5 == 0.0 and err3 == 0.0:
        return 0.0
    return abs(h) * err5 / math.sqrt(m * (err5 + 0.01 * err3))


@njit(cache=True, error_model="numpy", inline="always")
def next_step_size(err, h, rejected, err_acc=1.0, h_acc=0.0):
    """Step-size control of DOP853 (module docstring): the next h after an accepted step
    (err <= 1) or the retry after a rejected one; as in DOP853, a step accepted right after
    a rejection (``rejected``) does not let h grow.

    With the previous accepted step h_acc and its error err_acc (h_acc = 0: none), the
    next h is also limited by Gustafsson's predictive controller (Gustafsson 1994, ACM
    TOMS 20, 496; Hairer & Wanner, *Solving ODEs II*, sec. IV.8, as in RADAU5),

        h_new <= safe h (h / h_acc) (1 / err)^(1/8) (err_acc / err)^(1/8),

    which extrapolates a trend of shrinking steps: approaching a stick the steps of model A
    shrink by about 0.85 each, which the standard control follows one rejection behind, so
    that nearly every other attempt there was rejected (4.9 rejections per forcing period
    of 17.4 attempts at rtol 1e-10; 1.4 of 14.1 with the limit). The limit never lets h
    grow more than the standard control does."""
    fac11 = math.sqrt(math.sqrt(math.sqrt(err)))  # err^(1/8), cheaper than pow
    if err > 1.0:
        return h / min(FAC_SHRINK, fac11 / SAFETY)
    fac = max(FAC_GROW, min(FAC_SHRINK, fac11 / SAFETY))
    if h_acc > 0.0:
        e = max(err, 1e-4)
        fac_pred = (h_acc / h) * math.sqrt(math.sqrt(math.sqrt(e * e / err_acc))) / SAFETY
        fac = max(fac, min(FAC_SHRINK, fac_pred))
    h_new = h / fac
    return min(h_new, h) if rejected else h_new


@njit(cache=True, error_model="numpy", inline="always")
def fill_dense_at(
    g, fp, fcode, v0, vs, eta, lin, drive, const, slip_dir, modes, t, h, y, ks, y_stage, y_new,
    rc, cos_a, sin_a,
):  # fmt: skip
    """Dense-output rows rc (CONTD8, module docstring) of the accepted step from y to
    y_new, (cos_a, sin_a) as for :func:`attempt_step_at`: evaluates the last stage
    f(t + h, y_new) into ks[DOP_FSAL] (the next step's first) and the three extra stages
    13..15."""
    cos_t = shifted_cos(cos_a, sin_a, eta * t, eta * h) if eta != 0.0 else 0.0
    phase_field(
        g, fp, fcode, v0, vs, lin, drive, const, slip_dir, modes, cos_t, y_new, ks, DOP_FSAL
    )
    for st in range(DOP_FSAL + 1, DOP_STAGES_DENSE):
        _stage(g, fp, fcode, v0, vs, eta, lin, drive, const, slip_dir, modes, t, h, y, ks,
               y_stage, st, cos_a, sin_a)  # fmt: skip
    dense_rows(y, h, ks, y_new, rc)


@njit(cache=True, error_model="numpy", inline="always")
def dense_rows(y, h, ks, y_new, rc):
    """The CONTD8 rows rc of the step from y to y_new from its 16 stage derivatives ks (the
    last and extra ones evaluated): linear in (y, y_new, ks), so the tangent columns of
    :mod:`chaosmeas.sim.tangent` get theirs from their own stages through it too."""
    for i in range(y.size):
        dy = y_new[i] - y[i]
        bspl = h * ks[0, i] - dy
        rc[0, i] = y[i]
        rc[1, i] = dy
        rc[2, i] = bspl
        rc[3, i] = dy - h * ks[DOP_FSAL, i] - bspl
        for r in range(4):
            acc = 0.0
            for s in DOP_USED_DENSE:
                acc += DOP_D[r, s] * ks[s, i]
            rc[4 + r, i] = h * acc
