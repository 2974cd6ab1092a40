"""The 1 kHz controller: Cartesian impedance of the instrument with a null-space joint impedance
(Barra et al. eq. 1, with the corrections of NSO-METHOD.md §4), plus the hand and elbow
interaction wrenches. Pure: a numba kernel of arrays; it reads the measured state and the
settings and writes the commanded torques, the external forces and one log row. Nothing of
MuJoCo is touched here (the simulation module copies data in and out).

Control law, per step (all torques [N m], SI units):

    tau = g(q) + c(q, qd) + J^T F_cart + N^T tau_0                               (eq. 1, corr.)
    tau_0 = K (q_des - q) - D qd          (eq. 1 prints K (q - q_des): the sign is reversed)
    N^T = I - J^T (J#)^T,  J# = M^-1 J^T (J M^-1 J^T)^-1   (dynamically consistent projector)
    q_des = IK(current flange pose, ns_des, current GC)

* J (6x7) is the instrument-tip Jacobian (linear; angular) and M the joint-space inertia.
* F_cart: hand-guiding mode F = -D_c v (transparent: Cartesian damping only, no set point);
  set-point mode F = K_c e - D_c v with e the position / rotation-vector error to the target.
* ns_des and K come from the strategy (:mod:`app.strategies`). On a strategy or gain change
  the null-space torque is blended from the old settings to the new ones over a ramp
  (``beta`` from 0 to 1), so the torque does not jump.
* Velocity guard: above ``vel_guard`` x the LWR4+ velocity limit a joint gets extra damping
  ``d_brake`` (N m s/rad) proportional to the excess.
* Each joint error q_des - q in tau_0 is clamped at +-1 rad (a guard: it only acts where the
  IK passes a singular point and q1/q3 or q5/q7 flip by pi).
* Torques saturate at the LWR4+ torque limits.
* ``torque_offset``: the real arm's joint torque control is not exact (its joint torque sensors
  have offsets that drift); the motors produce the commanded torque plus these offsets. They
  are zero unless configured; the experiment draws them per trial (the same draws for every
  strategy), since they are what lets an unstiffened null space (DP) drift on a real LWR4+.

The hand is a 6-D spring-damper between the hand target and the handle, saturated at human
levels; the elbow push is a 3-D spring-damper between a target point and the elbow, saturated
at ``fe_max``. Both are applied as external generalized forces J^T W (what mj_applyFT does).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from app.kinematics import (
    D_BS,
    D_EW,
    D_SE,
    D_WF,
    JOINT_LIMITS,
    OK,
    TORQUE_LIMITS,
    VELOCITY_LIMITS,
    _arm_coefficients,
    _continuity_kernel,
    _eval_joints,
    _fk_kernel,
    _ns_kernel,
)
from app.strategies import null_space_target, wrap_angle

# --- parameter vector layout --------------------------------------------------------------------
P_STRATEGY = 0  # 0 DP, 1 FOP, 2 NSO
P_CENTRE = 1  # ROM centre c [rad]
P_HALF = 2  # ROM half-width dns [rad]
P_KMIN = 3  # [N m/rad]
P_KMAX = 4  # [N m/rad]
P_ALPHA = 5  # [1/rad]
P_D = 6  # sigmoid inflection distance [rad]
P_DNS_SG = 7  # safety margin [rad]
P_DAMPING = 8  # null-space damping D [N m s/rad]
P_K_FOP = 9  # FOP stiffness [N m/rad]
P_DC_LIN = 10  # Cartesian damping [N s/m]
P_DC_ROT = 11  # [N m s/rad]
P_KC_LIN = 12  # set-point stiffness [N/m]
P_KC_ROT = 13  # [N m/rad]
P_KH_LIN = 14  # hand stiffness [N/m]
P_DH_LIN = 15  # hand damping [N s/m]
P_KH_ROT = 16  # [N m/rad]
P_DH_ROT = 17  # [N m s/rad]
P_FH_MAX = 18  # hand force saturation [N]
P_MH_MAX = 19  # hand moment saturation [N m]
P_KE = 20  # elbow push stiffness [N/m]
P_DE = 21  # elbow push damping [N s/m]
P_FE_MAX = 22  # elbow push saturation [N]
P_VEL_GUARD = 23  # fraction of the velocity limit where the guard starts
P_D_BRAKE = 24  # guard damping [N m s/rad]
P_SING = 25  # singular-distance threshold [m] (wrist from the vertical, elbow from the axis)
P_OFFSET = 26  # 7 joint-torque errors of the robot's torque control [N m] (added after saturation)
N_PARAMS = 33

# --- persistent controller state ----------------------------------------------------------------
S_NS = 0  # unwrapped ns of the last step [rad]
S_NS_VALID = 1  # 1 once ns was defined at least once
S_ROMP_LO = 2
S_ROMP_HI = 3
S_BETA = 4  # ramp progress 0..1 (1 = new settings fully in)
S_BETA_RATE = 5  # ramp increment per step
S_DT = 6  # time step [s]
N_STATE = 7

# --- target vectors -----------------------------------------------------------------------------
# hand / tool target: [active, px, py, pz, R (row-major, 9)]; elbow: [active, px, py, pz]
N_POSE_TARGET = 13

# --- status bits --------------------------------------------------------------------------------
BIT_UNREACHABLE = 1
BIT_SINGULAR = 2
BIT_JOINT_LIMIT = 4
BIT_VELOCITY = 8
BIT_TORQUE = 16
BIT_RECOVERED = 32
BIT_ROMP_KEPT = 64
BIT_NOT_FINITE = 128

# --- log row layout -----------------------------------------------------------------------------
L_T = 0
L_Q = 1
L_QD = 8
L_TAU = 15
L_TAU_EXT = 22
L_NS = 29
L_NS_DES = 30
L_ROM = 31  # lo, hi
L_ROMP = 33  # lo, hi
L_CONT = 35  # lo, hi (nan, nan when infeasible)
L_K = 37
L_P_TOOL = 38
L_R_TOOL = 41  # 9, row-major
L_P_HANDLE = 50
L_HAND_F = 53
L_HAND_M = 56
L_ELBOW_F = 59
L_STATUS = 62
L_STRATEGY = 63
L_ROMP_FLAG = 64
L_P_ELBOW = 65
L_BETA = 68
N_LOG = 69

JOINT_LIMITS_K = JOINT_LIMITS.copy()
TORQUE_LIMITS_K = TORQUE_LIMITS.copy()
VELOCITY_LIMITS_K = VELOCITY_LIMITS.copy()
_JOINT_LIMIT_WARN = math.radians(0.5)  # status joint_limit within 0.5 deg of a limit
_ERR_CLAMP = 1.0  # [rad] bound of each joint error in the null-space elastic term


@njit(cache=True)
def _cholesky_solve(A, n, b, x):
    """Solve A x = b for a symmetric positive definite n x n A (Cholesky, no pivoting).
    Returns the smallest pivot (<= 0 when A is not positive definite)."""
    Lm = np.zeros((n, n))
    min_pivot = math.inf
    for i in range(n):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= Lm[i, k] * Lm[j, k]
            if i == j:
                if s <= 0.0:
                    return s
                Lm[i, i] = math.sqrt(s)
                min_pivot = min(min_pivot, s)
            else:
                Lm[i, j] = s / Lm[j, j]
    m = b.shape[1]
    for c in range(m):
        for i in range(n):
            s = b[i, c]
            for k in range(i):
                s -= Lm[i, k] * x[k, c]
            x[i, c] = s / Lm[i, i]
        for i in range(n - 1, -1, -1):
            s = x[i, c]
            for k in range(i + 1, n):
                s -= Lm[k, i] * x[k, c]
            x[i, c] = s / Lm[i, i]
    return min_pivot


@njit(cache=True)
def _rotvec_error(Rd, R, out):
    """Rotation vector [rad] of Rd R^T (world frame): the axis-angle error from R to Rd, via the
    unit quaternion of Rd R^T (Shepperd's method) with w >= 0, so |out| <= pi."""
    m = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            m[i, j] = Rd[i, 0] * R[j, 0] + Rd[i, 1] * R[j, 1] + Rd[i, 2] * R[j, 2]
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, \
            (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, \
            (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, \
            (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, \
            (m[1, 2] + m[2, 1]) / s, 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    vn = math.sqrt(x * x + y * y + z * z)
    if vn < 1e-15:
        out[0], out[1], out[2] = 0.0, 0.0, 0.0
        return
    angle = 2.0 * math.atan2(vn, w)
    out[0], out[1], out[2] = angle * x / vn, angle * y / vn, angle * z / vn


@njit(cache=True)
def _saturate(v, limit):
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if n > limit:
        f = limit / n
        v[0] *= f
        v[1] *= f
        v[2] *= f


@njit(cache=True)
def _reach_ok(target, offset):
    """False when the flange pose implied by a target [active, p (3), R (9)] of an instrument
    point at ``offset`` (flange frame) puts the wrist beyond the arm's reach (1 mm to spare)."""
    fx = target[1] - (target[4] * offset[0] + target[5] * offset[1] + target[6] * offset[2])
    fy = target[2] - (target[7] * offset[0] + target[8] * offset[1] + target[9] * offset[2])
    fz = target[3] - (target[10] * offset[0] + target[11] * offset[1] + target[12] * offset[2])
    wx = fx - D_WF * target[6]
    wy = fy - D_WF * target[9]
    wz = fz - D_WF * target[12] - D_BS
    L = math.sqrt(wx * wx + wy * wy + wz * wz)
    return abs(D_SE - D_EW) + 1e-3 < L < D_SE + D_EW - 1e-3


@njit(cache=True)
def project_null_space(M, J, tau0, out):
    """Dynamically consistent null-space projection [N m] (Khatib; NSO-METHOD.md §4):

        out = N^T tau0 = tau0 - J^T Lambda J M^-1 tau0,   Lambda = (J M^-1 J^T)^-1

    with M (7x7) the joint-space inertia [kg m^2] and J (6x7) the task Jacobian, so that
    J M^-1 N^T tau0 = 0: the null-space torque accelerates no task coordinate. Near a kinematic
    singularity (J M^-1 J^T ill-conditioned: smallest Cholesky pivot below 1e-8 of its trace)
    Lambda is damped, (J M^-1 J^T + 1e-4 tr I)^-1, and True is returned."""
    rhs = np.empty((7, 7))  # [J^T | tau0]
    for i in range(7):
        for r in range(6):
            rhs[i, r] = J[r, i]
        rhs[i, 6] = tau0[i]
    X = np.empty((7, 7))  # M^-1 [J^T | tau0]
    if _cholesky_solve(M, 7, rhs, X) <= 0.0:
        for i in range(7):  # M not positive definite (never for a valid model): no projection
            out[i] = tau0[i]
        return True
    A = np.empty((6, 6))  # J M^-1 J^T
    z = np.empty((6, 1))  # J M^-1 tau0
    for r in range(6):
        for c in range(6):
            s = 0.0
            for i in range(7):
                s += J[r, i] * X[i, c]
            A[r, c] = s
        s = 0.0
        for i in range(7):
            s += J[r, i] * X[i, 6]
        z[r, 0] = s
    w = np.zeros((6, 1))
    trace = A[0, 0] + A[1, 1] + A[2, 2] + A[3, 3] + A[4, 4] + A[5, 5]
    damped = _cholesky_solve(A, 6, z, w) < 1e-8 * trace
    if damped:
        lam2 = 1e-4 * trace
        for r in range(6):
            A[r, r] += lam2
        _cholesky_solve(A, 6, z, w)
    for i in range(7):
        s = tau0[i]
        for r in range(6):
            s -= J[r, i] * w[r, 0]
        out[i] = s
    return damped


@njit(cache=True)
def _null_torque(params, ns, cont_kind, cont_lo, cont_hi, last_lo, last_hi, coef, q4, g2, g6,
                 ik_ok, q, qd, tau0, qdes):
    """tau_0 = K (q_des - q) - D qd for one parameter set; returns the strategy outputs."""
    ns_des, K, rom_lo, rom_hi, romp_lo, romp_hi, flag = null_space_target(
        int(params[P_STRATEGY]), ns, params[P_CENTRE], params[P_HALF], cont_kind, cont_lo,
        cont_hi, last_lo, last_hi, params[P_KMIN], params[P_KMAX], params[P_ALPHA], params[P_D],
        params[P_DNS_SG], params[P_K_FOP])
    D = params[P_DAMPING]
    if ik_ok and K > 0.0:
        _eval_joints(coef, q4, g2, g6, ns_des, qdes)
        for i in range(7):
            # no wrapping: every joint range is narrower than 2 pi, so the plain difference is
            # the way the joint can actually go; clamped at +-1 rad as a guard against the
            # pi-flips of q1/q3 (q5/q7) where the IK passes a singular point q2 = 0 (q6 = 0)
            err = min(_ERR_CLAMP, max(-_ERR_CLAMP, qdes[i] - q[i]))
            tau0[i] = K * err - D * qd[i]
    else:
        for i in range(7):
            tau0[i] = -D * qd[i]
    return ns_des, K, rom_lo, rom_hi, romp_lo, romp_hi, flag


@njit(cache=True)
def control_step(t, q, qd, M, Jp, Jr, bias, p_tool, R_tool, Je, p_elbow_body, instrument,
                 params, prev_params, state, hand, tool, elbow, ctrl, qfrc, log, row):
    """One control step. Inputs: time t [s]; q, qd (7); M (7x7); Jp, Jr (3x7) tool-tip
    Jacobians; bias (7) = c(q, qd) + g(q); tool pose p_tool (3), R_tool (3x3); Je (3x7) elbow
    Jacobian (used when elbow[0] > 0); p_elbow_body (3) the elbow point; instrument (2x3) the
    handle's and the tip's positions in the flange frame [m] (the instrument frames share the
    flange's orientation); params / prev_params (N_PARAMS); state
    (N_STATE, updated); targets hand, tool (13: active, p, R row-major — hand: the handle's
    target; tool: the tip's target), elbow (4). Outputs: ctrl (7) commanded motor torques,
    qfrc (7) external generalized forces, and row ``row`` of the ring buffer log (n, N_LOG).
    Returns the status bits."""
    status = 0
    for i in range(7):
        if not (math.isfinite(q[i]) and math.isfinite(qd[i])):
            for j in range(7):
                ctrl[j] = 0.0
                qfrc[j] = 0.0
            return BIT_NOT_FINITE
    # --- kinematics of the measured state (own closed form, agrees with MuJoCo to 1e-9) ----------
    T = np.empty((4, 4))
    pts = np.empty((3, 3))
    _fk_kernel(q, T, pts)
    ns_raw, h, offset = _ns_kernel(pts)
    sing = params[P_SING]
    ns = state[S_NS]
    if h > 1e-12 and offset > 1e-12:
        if state[S_NS_VALID] > 0.0:
            ns = state[S_NS] + wrap_angle(ns_raw - state[S_NS])
        else:
            ns = ns_raw
            state[S_NS_VALID] = 1.0
    if h < sing or offset < sing:
        status |= BIT_SINGULAR
    g2 = 1.0 if q[1] >= 0.0 else -1.0
    g4 = 1.0 if q[3] >= 0.0 else -1.0
    g6 = 1.0 if q[5] >= 0.0 else -1.0
    for i in range(7):
        if abs(q[i]) >= JOINT_LIMITS_K[i] - _JOINT_LIMIT_WARN:
            status |= BIT_JOINT_LIMIT
        if abs(qd[i]) > VELOCITY_LIMITS_K[i]:
            status |= BIT_VELOCITY
    # --- continuity interval (eq. 9) and the IK table of the current flange pose -----------------
    cont = np.empty(2)
    coef = np.empty((18, 3))
    st, cont_kind = _continuity_kernel(T, g2, g4, g6, ns, JOINT_LIMITS_K, 0.0, cont)
    st2, q4 = _arm_coefficients(T, g2, g4, g6, coef)
    ik_ok = st == OK and st2 == OK and (status & BIT_SINGULAR) == 0
    if st != OK:
        cont_kind = 0
    if cont_kind == 0:
        cont[0], cont[1] = math.nan, math.nan
        if st == OK:
            status |= BIT_ROMP_KEPT | BIT_JOINT_LIMIT
    # --- null-space torque, blended over the ramp after a settings change ------------------------
    tau0 = np.empty(7)
    qdes = np.empty(7)
    last_lo, last_hi = state[S_ROMP_LO], state[S_ROMP_HI]
    ns_des, K, rom_lo, rom_hi, romp_lo, romp_hi, flag = _null_torque(
        params, ns, cont_kind, cont[0], cont[1], last_lo, last_hi, coef, q4, g2, g6, ik_ok, q,
        qd, tau0, qdes)
    beta = state[S_BETA]
    if beta < 1.0:
        tau_old = np.empty(7)
        _, K_old, _, _, _, _, _ = _null_torque(
            prev_params, ns, cont_kind, cont[0], cont[1], last_lo, last_hi, coef, q4, g2, g6,
            ik_ok, q, qd, tau_old, qdes)
        # smoothstep keeps d(tau)/dt continuous at both ends of the ramp
        b = beta * beta * (3.0 - 2.0 * beta)
        for i in range(7):
            tau0[i] = (1.0 - b) * tau_old[i] + b * tau0[i]
        K = (1.0 - b) * K_old + b * K
        state[S_BETA] = min(1.0, beta + state[S_BETA_RATE])
    state[S_ROMP_LO], state[S_ROMP_HI] = romp_lo, romp_hi
    state[S_NS] = ns
    # --- task-space quantities -------------------------------------------------------------------
    v = np.empty(6)  # tool twist: linear, angular
    for r in range(3):
        a = 0.0
        b2 = 0.0
        for i in range(7):
            a += Jp[r, i] * qd[i]
            b2 += Jr[r, i] * qd[i]
        v[r] = a
        v[3 + r] = b2
    F = np.empty(6)
    F[0] = -params[P_DC_LIN] * v[0]
    F[1] = -params[P_DC_LIN] * v[1]
    F[2] = -params[P_DC_LIN] * v[2]
    F[3] = -params[P_DC_ROT] * v[3]
    F[4] = -params[P_DC_ROT] * v[4]
    F[5] = -params[P_DC_ROT] * v[5]
    if tool[0] > 0.0:
        Rd = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                Rd[i, j] = tool[4 + 3 * i + j]
        erot = np.empty(3)
        _rotvec_error(Rd, R_tool, erot)
        for i in range(3):
            F[i] += params[P_KC_LIN] * (tool[1 + i] - p_tool[i])
            F[3 + i] += params[P_KC_ROT] * erot[i]
    # --- dynamically consistent projection of tau_0 ----------------------------------------------
    J = np.empty((6, 7))
    for i in range(7):
        for r in range(3):
            J[r, i] = Jp[r, i]
            J[3 + r, i] = Jr[r, i]
    tau_ns = np.empty(7)
    if project_null_space(M, J, tau0, tau_ns):
        status |= BIT_SINGULAR
    # --- commanded torque ------------------------------------------------------------------------
    saturated = False
    tau_cmd = np.empty(7)
    for i in range(7):
        tau = bias[i] + tau_ns[i]
        for r in range(6):
            tau += J[r, i] * F[r]
        vl = params[P_VEL_GUARD] * VELOCITY_LIMITS_K[i]
        if abs(qd[i]) > vl:
            excess = abs(qd[i]) - vl
            tau -= params[P_D_BRAKE] * excess * (1.0 if qd[i] > 0.0 else -1.0)
        lim = TORQUE_LIMITS_K[i]
        if tau > lim:
            tau = lim
            saturated = True
        elif tau < -lim:
            tau = -lim
            saturated = True
        ctrl[i] = tau + params[P_OFFSET + i]
        tau_cmd[i] = tau
    if saturated:
        status |= BIT_TORQUE
    # --- the hand: 6-D spring-damper between the hand target and the handle ----------------------
    p_h = np.empty(3)
    r = np.empty(3)  # handle - tip, world frame
    for i in range(3):
        r[i] = (R_tool[i, 0] * (instrument[0, 0] - instrument[1, 0])
                + R_tool[i, 1] * (instrument[0, 1] - instrument[1, 1])
                + R_tool[i, 2] * (instrument[0, 2] - instrument[1, 2]))
        p_h[i] = p_tool[i] + r[i]
    Fh = np.zeros(3)
    Mh = np.zeros(3)
    if hand[0] > 0.0:
        # handle velocity v_h = v + w x r
        vh0 = v[0] + v[4] * r[2] - v[5] * r[1]
        vh1 = v[1] + v[5] * r[0] - v[3] * r[2]
        vh2 = v[2] + v[3] * r[1] - v[4] * r[0]
        Fh[0] = params[P_KH_LIN] * (hand[1] - p_h[0]) - params[P_DH_LIN] * vh0
        Fh[1] = params[P_KH_LIN] * (hand[2] - p_h[1]) - params[P_DH_LIN] * vh1
        Fh[2] = params[P_KH_LIN] * (hand[3] - p_h[2]) - params[P_DH_LIN] * vh2
        _saturate(Fh, params[P_FH_MAX])
        Rd = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                Rd[i, j] = hand[4 + 3 * i + j]
        erot = np.empty(3)
        _rotvec_error(Rd, R_tool, erot)  # the handle has the tool's orientation
        for i in range(3):
            Mh[i] = params[P_KH_ROT] * erot[i] - params[P_DH_ROT] * v[3 + i]
        _saturate(Mh, params[P_MH_MAX])
        if not _reach_ok(hand, instrument[0]):
            status |= BIT_UNREACHABLE
    if tool[0] > 0.0 and not _reach_ok(tool, instrument[1]):
        status |= BIT_UNREACHABLE
    # moment about the tip: M + r x F
    Mt0 = Mh[0] + r[1] * Fh[2] - r[2] * Fh[1]
    Mt1 = Mh[1] + r[2] * Fh[0] - r[0] * Fh[2]
    Mt2 = Mh[2] + r[0] * Fh[1] - r[1] * Fh[0]
    Fe = np.zeros(3)
    if elbow[0] > 0.0:
        ve = np.zeros(3)
        for rr in range(3):
            for i in range(7):
                ve[rr] += Je[rr, i] * qd[i]
        for i in range(3):
            Fe[i] = params[P_KE] * (elbow[1 + i] - p_elbow_body[i]) - params[P_DE] * ve[i]
        _saturate(Fe, params[P_FE_MAX])
    for i in range(7):
        qfrc[i] = (Jp[0, i] * Fh[0] + Jp[1, i] * Fh[1] + Jp[2, i] * Fh[2]
                   + Jr[0, i] * Mt0 + Jr[1, i] * Mt1 + Jr[2, i] * Mt2
                   + Je[0, i] * Fe[0] + Je[1, i] * Fe[1] + Je[2, i] * Fe[2])
    # --- log row ---------------------------------------------------------------------------------
    lg = log[row]
    lg[L_T] = t
    for i in range(7):
        lg[L_Q + i] = q[i]
        lg[L_QD + i] = qd[i]
        lg[L_TAU + i] = tau_cmd[i]
        lg[L_TAU_EXT + i] = qfrc[i]
    lg[L_NS] = ns
    lg[L_NS_DES] = ns_des
    lg[L_ROM], lg[L_ROM + 1] = rom_lo, rom_hi
    lg[L_ROMP], lg[L_ROMP + 1] = romp_lo, romp_hi
    lg[L_CONT], lg[L_CONT + 1] = cont[0], cont[1]
    lg[L_K] = K
    for i in range(3):
        lg[L_P_TOOL + i] = p_tool[i]
        lg[L_P_HANDLE + i] = p_h[i]
        lg[L_HAND_F + i] = Fh[i]
        lg[L_HAND_M + i] = Mh[i]
        lg[L_ELBOW_F + i] = Fe[i]
        lg[L_P_ELBOW + i] = pts[1, i]
        for j in range(3):
            lg[L_R_TOOL + 3 * i + j] = R_tool[i, j]
    lg[L_STATUS] = status
    lg[L_STRATEGY] = params[P_STRATEGY]
    lg[L_ROMP_FLAG] = flag
    lg[L_BETA] = state[S_BETA]
    return status
