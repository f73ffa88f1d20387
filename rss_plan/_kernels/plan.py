"""The streaming guard's plan kernels: a ruckig plan sampled, assembly- and torque-checked in compiled code.

Private. :class:`rss_plan.planning.streaming.backend.Backend` packs a plan's
per-drive profiles (:data:`PW` columns a drive, ``PR_*``), and these kernels
evaluate them exactly as ruckig's ``Trajectory.at_time`` does (the same
arithmetic in the same order: the tests hold them equal bit for bit), so that
a candidate plan costs one numba call instead of a Python call per sample:

- :func:`samples`: the assembly check's sample times and drive angles (the
  rule of ``Backend.samples``);
- :func:`verify`: the warm-started chain along them
  (:func:`rss_plan._kernels.chain.chain`), stopping at the first sample that
  fails, then (with the torque guard) the drive torques at those samples and
  at every phase switch of every drive (:func:`torque_times`), stopping at the
  first sample over the capacity.

Each costs at most a bounded amount of work a sample (one Newton solve, one
inverse dynamics), and the samples of a plan are bounded by its duration and
travel (``Backend.samples``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import chain as _kc
from . import dynamics as _kd
from . import fk as _kf
from . import leg as _k
from .jit import compiled_only, inlined
from .leg import LEG_L1, LEG_L2, LEG_SIGMA

# Columns of one drive's packed profile: the 7 phase durations, jerks, and the 8 accelerations, velocities and
# positions at the phase starts (and the end), the brake pre-profile's 2 durations, jerks, accelerations,
# velocities and positions, and the brake's duration.
PR_T, PR_J, PR_A, PR_V, PR_P = 0, 7, 14, 22, 30
PR_BT, PR_BJ, PR_BA, PR_BV, PR_BP, PR_BD = 38, 40, 42, 44, 46, 48
PW = 49

# torque_check's outcome codes
TQ_OK, TQ_OVER, TQ_NO_POSE, TQ_NOT_FINITE = 0, 1, 2, 3

# Typed int64 numbers, not literals, for arguments that other callers pass as variables: a literal argument
# compiles the callee once more for it (fk.newton and chain.chain_row each had a second specialization).
FK_MAX_ITER = np.int64(60)  # Newton iterations of a torque sample's FK
FIRST_ROW = np.int64(0)


@inlined
def _integrate(t, p0, v0, a0, j):
    # ruckig's integrate(): the same expression, in the same order
    return p0 + t * (v0 + t * (a0 / 2 + t * j / 6)), v0 + t * (a0 + t * j / 2), a0 + t * j


@numba.njit(cache=True, error_model="numpy")
def drive_state(prof, d, duration, time):
    """Position, velocity, acceleration of drive ``d`` at ``time`` [s] (ruckig's ``at_time``, one section)."""
    t_sum = 0.0
    for q in range(7):
        t_sum += prof[d, PR_T + q]
    bd = prof[d, PR_BD]
    if time >= duration:
        t_diff = time - (bd + t_sum)
        return _integrate(t_diff, prof[d, PR_P + 7], prof[d, PR_V + 7], prof[d, PR_A + 7], 0.0)
    t_diff = time
    if bd > 0.0:
        if t_diff < bd:
            index = 0 if t_diff < prof[d, PR_BT] else 1
            if index > 0:
                t_diff -= prof[d, PR_BT]
            return _integrate(
                t_diff,
                prof[d, PR_BP + index],
                prof[d, PR_BV + index],
                prof[d, PR_BA + index],
                prof[d, PR_BJ + index],
            )
        t_diff -= bd
    if t_diff >= t_sum:
        return _integrate(t_diff - t_sum, prof[d, PR_P + 7], prof[d, PR_V + 7], prof[d, PR_A + 7], 0.0)
    # upper_bound over the cumulative phase ends
    index = 0
    start = 0.0
    acc = 0.0
    while index < 7:
        acc += prof[d, PR_T + index]
        if acc > t_diff:
            break
        start = acc
        index += 1
    if index > 0:
        t_diff -= start
    return _integrate(
        t_diff, prof[d, PR_P + index], prof[d, PR_V + index], prof[d, PR_A + index], prof[d, PR_J + index]
    )


@compiled_only(error_model="numpy")
def _positions(prof, duration, time, out):
    for d in range(6):
        out[d] = drive_state(prof, d, duration, time)[0]


@inlined
def _pieces(prof, duration, t, p, p_prev, bow, step):
    """The drive angles at ``t`` into ``p`` (6,), and into how many pieces the interval from ``p_prev`` splits."""
    _positions(prof, duration, t, p)
    travel = 0.0
    for d in range(6):
        travel = max(travel, abs(p[d] - p_prev[d]))
    return int(math.ceil((travel + bow) / step))


@inlined
def _coarse_grid(duration, coarse_h):
    """The coarse intervals of a plan's samples: (how many, their length [s]), at most ``coarse_h`` each."""
    n_coarse = max(1, int(math.ceil(duration / coarse_h - 1e-9)))
    return n_coarse, duration / n_coarse


@compiled_only(error_model="numpy")
def _row_count(prof, duration, start, coarse_h, bow, step):
    """How many samples :func:`samples` gives (its first pass)."""
    n_coarse, big_h = _coarse_grid(duration, coarse_h)
    p_prev = start.copy()
    p = np.empty(6)
    count = 0
    for j in range(1, n_coarse + 1):
        t = duration if j == n_coarse else j * big_h
        count += _pieces(prof, duration, t, p, p_prev, bow, step)
        _k.copy_into(p_prev, p)
    return count


@numba.njit(cache=True, error_model="numpy")
def check_size(prof, duration, start, grid, torque):
    """At most how many samples :func:`verify` walks (chain rows, and with ``torque`` torque samples: the
    rows' and the phase switches')."""
    rows = _row_count(prof, duration, start, grid[0], grid[1], grid[2])
    return rows + (rows + _switches(prof, duration).shape[0] if torque else 0)


@numba.njit(cache=True, error_model="numpy")
def samples(prof, duration, start, coarse_h, bow, step):
    """The assembly check's sample times (n,) and drive angles (n, 6), the rule of ``Backend.samples``."""
    n_coarse, big_h = _coarse_grid(duration, coarse_h)
    count = _row_count(prof, duration, start, coarse_h, bow, step)
    p_prev = start.copy()
    p = np.empty(6)
    times = np.empty(count)
    thetas = np.empty((count, 6))
    t_prev = 0.0
    k = 0
    for j in range(1, n_coarse + 1):
        t = duration if j == n_coarse else j * big_h
        pieces = _pieces(prof, duration, t, p, p_prev, bow, step)
        for i in range(1, pieces):
            ti = t_prev + (t - t_prev) * i / pieces
            times[k] = ti
            _positions(prof, duration, ti, thetas[k])
            k += 1
        times[k] = t
        _k.copy_into(thetas[k], p)
        k += 1
        t_prev = t
        _k.copy_into(p_prev, p)
    return times, thetas


@inlined
def _velocity_roots(v0, a0, j, length, roots):
    """Times in (0, length) where v0 + a0 t + j t^2 / 2 = 0 into ``roots`` (2,); returns their count."""
    n = 0
    if j == 0.0:
        if a0 != 0.0:
            t = -v0 / a0
            if 0.0 < t < length:
                roots[0] = t
                n = 1
        return n
    disc = a0 * a0 - 2.0 * j * v0
    if disc < 0.0:
        return 0
    sq = math.sqrt(disc)
    for t in ((-a0 - sq) / j, (-a0 + sq) / j):
        if 0.0 < t < length:
            roots[n] = t
            n += 1
    return n


@numba.njit(cache=True, error_model="numpy")
def extrema(prof, duration, out):
    """Each drive's smallest and largest position over the plan, ``out`` (6, 2), as :func:`drive_state` gives
    them (the setpoints' own formula): at the plan's ends, at every phase switch (brake pre-profile, profile,
    and where a drive's profile ends before the plan does) and wherever a phase's velocity crosses zero."""
    roots = np.empty(2)
    for d in range(6):
        lo = hi = drive_state(prof, d, duration, 0.0)[0]
        end = drive_state(prof, d, duration, duration)[0]
        lo, hi = min(lo, end), max(hi, end)
        start = 0.0
        # the brake pre-profile's two phases, the profile's seven, then the rest of the plan (its last state)
        for q in range(10):
            if q < 2:
                length, v0, a0, j = (
                    prof[d, PR_BT + q],
                    prof[d, PR_BV + q],
                    prof[d, PR_BA + q],
                    prof[d, PR_BJ + q],
                )
                if prof[d, PR_BD] <= 0.0:
                    continue
            elif q < 9:
                i = q - 2
                length, v0, a0, j = prof[d, PR_T + i], prof[d, PR_V + i], prof[d, PR_A + i], prof[d, PR_J + i]
            else:
                length, v0, a0, j = duration - start, prof[d, PR_V + 7], prof[d, PR_A + 7], 0.0
            if start >= duration:
                break
            if start > 0.0:
                p = drive_state(prof, d, duration, start)[0]
                lo, hi = min(lo, p), max(hi, p)
            for r in range(_velocity_roots(v0, a0, j, length, roots)):
                t = start + roots[r]
                if t < duration:
                    p = drive_state(prof, d, duration, t)[0]
                    lo, hi = min(lo, p), max(hi, p)
            start += length
        out[d, 0], out[d, 1] = lo, hi


@compiled_only(error_model="numpy")
def _switches(prof, duration):
    """Every drive's phase switches strictly inside the plan, sorted and distinct."""
    out = np.empty(6 * 9)
    k = 0
    for d in range(6):
        t = 0.0
        for q in range(2):
            t += prof[d, PR_BT + q]
            if 0.0 < t < duration:
                out[k] = t
                k += 1
        for q in range(7):
            t += prof[d, PR_T + q]
            if 0.0 < t < duration:
                out[k] = t
                k += 1
    return _distinct(np.sort(out[:k]))


@inlined
def _distinct(srt):
    m = 0
    for q in range(srt.shape[0]):
        if m == 0 or srt[q] != srt[m - 1]:
            srt[m] = srt[q]
            m += 1
    return srt[:m]


@numba.njit(cache=True, error_model="numpy")
def torque_times(prof, duration, times):
    """The sorted, distinct union of ``times`` and every drive's phase switches strictly inside the plan.

    (:func:`verify` visits the same union in the same order as it walks the samples.)
    """
    switches = _switches(prof, duration)
    return _distinct(np.sort(np.concatenate((times, switches))))


@compiled_only(error_model="numpy")
def _fk_from(legs, theta, pos, rot, tol, max_it, jac, work, rhs, step, arm, tips):
    """:func:`rss_plan.kinematics.fk` of one configuration from the pose (pos (3,), rot (9,)), in place.

    Returns its FKStatus code.
    """
    for i in range(6):
        tips[i, 0], tips[i, 1], tips[i, 2] = _k.crank_tip(legs, i, math.sin(theta[i]), math.cos(theta[i]))
    res, _ = _kf.newton(legs, tips, pos, rot, tol, max_it, _kf.FK_PIVOT, jac, work, rhs, step, arm)
    if not res <= tol:
        return 1
    for i in range(6):  # the pose must give these angles back on the platform's branches
        dx, dy, dz = _k.leg_vector(rot, legs, i, pos[0], pos[1], pos[2])
        kk = _k.closure_k(dx * dx + dy * dy + dz * dz, legs[i, LEG_L1], legs[i, LEG_L2])
        a, b = _k.crank_plane(legs, i, dx, dy, dz)
        y, x = _k.branch_yx(a, b, kk, legs[i, LEG_SIGMA], math.sqrt(max(a * a + b * b - kk * kk, 0.0)))
        gap = (math.atan2(y, x) - theta[i] + math.pi) % (2.0 * math.pi) - math.pi
        if not abs(gap) < 1e-6:
            return 2
    return 0


# The torque check's history of its poses (hist, (18,)): how many, the last two positions, the last rotation
# (row-major) and the last two times.
H_COUNT, H_POS1, H_POS0, H_ROT, H_T1, H_T0 = 0, 1, 4, 7, 16, 17


@compiled_only(error_model="numpy")
def _torque_at(legs, model, body, prof, duration, t, guess, at_row, limit, no_load, flat, out, w, hist):
    """Torque check at time ``t``: a ``TQ_*`` code, ``out`` as for :func:`verify`.

    The pose comes from forward kinematics to fk's tolerance and on the
    platform's branches (as :func:`rss_plan.kinematics.fk`), started at the
    checked pose ``guess`` (6,) of the chain row at or after ``t`` when ``t``
    is that row's time (``at_row``), else at the position extrapolated in time
    from the last two torque samples' poses with the last rotation (``hist``,
    updated here), and if that does not converge on the branches, at ``guess``.
    """
    pos, rot, th, om, al, tau, rot9, jac, work, rhs, step, arm, tips, dw = w
    for d in range(6):
        th[0, d], om[0, d], al[0, d] = drive_state(prof, d, duration, t)
    status = 1
    if hist[H_COUNT] >= 1.0 and not at_row:
        for q in range(3):
            p1 = hist[H_POS1 + q]
            if hist[H_COUNT] >= 2.0:
                p1 += (p1 - hist[H_POS0 + q]) * (t - hist[H_T1]) / (hist[H_T1] - hist[H_T0])
            pos[0, q] = p1
        for q in range(9):
            rot9[q] = hist[H_ROT + q]
        status = _fk_from(legs, th[0], pos[0], rot9, 1e-10, FK_MAX_ITER, jac, work, rhs, step, arm, tips)
    if status != 0:
        pos[0, 0], pos[0, 1], pos[0, 2] = guess[0], guess[1], guess[2]
        _k.rpy_matrix(guess[3], guess[4], guess[5], rot9)
        status = _fk_from(legs, th[0], pos[0], rot9, 1e-10, FK_MAX_ITER, jac, work, rhs, step, arm, tips)
    if status != 0:
        out[0] = t
        out[1] = status
        return TQ_NO_POSE
    for q in range(3):
        hist[H_POS0 + q] = hist[H_POS1 + q]
        hist[H_POS1 + q] = pos[0, q]
    for q in range(9):
        hist[H_ROT + q] = rot9[q]
    hist[H_T0] = hist[H_T1]
    hist[H_T1] = t
    hist[H_COUNT] += 1.0
    for r in range(3):
        for c in range(3):
            rot[0, r, c] = rot9[3 * r + c]
    bad = _kd.drive_torques_in(legs, model, body, pos, rot, th, om, al, tau, dw)
    finite = bad < 0
    for i in range(6):
        finite = finite and math.isfinite(tau[0, i])
    if not finite:
        out[0] = t
        return TQ_NOT_FINITE
    worst = -1.0
    wi = 0
    for i in range(6):
        cap = limit[i] if flat else limit[i] * max(0.0, 1.0 - abs(om[0, i]) / no_load[i])
        mag = abs(tau[0, i])
        ratio = mag / cap if cap > 0.0 else (0.0 if mag == 0.0 else math.inf)
        if ratio > worst:
            worst, wi = ratio, i
    if worst > 1.0:
        cap = limit[wi] if flat else limit[wi] * max(0.0, 1.0 - abs(om[0, wi]) / no_load[wi])
        out[0], out[1], out[2], out[3], out[4] = t, tau[0, wi], om[0, wi], cap, wi
        return TQ_OVER
    return TQ_OK


@compiled_only()
def _torque_scratch():
    return (
        np.empty((1, 3)),
        np.empty((1, 3, 3)),
        np.empty((1, 6)),
        np.empty((1, 6)),
        np.empty((1, 6)),
        np.empty((1, 6)),
        np.empty(9),
        np.empty((6, 6)),
        np.empty((6, 6)),
        np.empty(6),
        np.empty(6),
        np.empty((6, 3)),
        np.empty((6, 3)),
        _kd.scratch(),
    )


# A verify walk's state (walk (WALK_N,), float64), all that one call of walk_steps leaves for the next: the
# coarse interval j, its pieces and the next piece, the chain rows and torque samples so far, the next phase
# switch, the time of the last torque sample, the start time of interval j, the determinant sign at the last
# good row, the drive angles at the start and at the end of interval j, the chain's position, its last two
# good positions and its rotation (chain_start's first four items), the torque check's history (hist of
# _torque_at), and the phase switches (their count, then at most 6 * 9 times).
W_J, W_PIECES, W_PIECE, W_S, W_K, W_Q, W_LAST, W_TPREV, W_SIGN = range(9)
W_PPREV, W_P, W_CHAIN, W_HIST, W_NSW, W_SW = 9, 15, 21, 39, 57, 58
WALK_N = W_SW + 6 * 9
#: A budget of samples no plan reaches: :func:`verify` walks the whole plan in one call.
WHOLE_PLAN = np.int64(2**62)


@numba.njit(cache=True, error_model="numpy")
def walk_start(prof, duration, start, pose0, params, torque, walk):
    """The state ``walk`` (WALK_N,) of a walk of :func:`walk_steps` at the start of a plan from drive angles
    ``start`` (6,) at pose ``pose0`` (6,)."""
    walk[W_J] = 1.0
    walk[W_PIECES] = 0.0
    walk[W_PIECE] = 1.0
    walk[W_S] = 0.0
    walk[W_K] = 0.0
    walk[W_Q] = 0.0
    walk[W_LAST] = -1.0
    walk[W_TPREV] = 0.0
    walk[W_SIGN] = params[_kc.P_SIGN]
    for d in range(6):
        walk[W_PPREV + d] = start[d]
        walk[W_P + d] = 0.0
    _chain_state(_kc.chain_start(pose0), walk, True)
    for q in range(18):
        walk[W_HIST + q] = 0.0
    switches = _switches(prof, duration) if torque else np.empty(0)
    walk[W_NSW] = switches.shape[0]
    for q in range(switches.shape[0]):
        walk[W_SW + q] = switches[q]


@inlined
def _chain_state(state, walk, save):
    """Copy the chain state's lasting items (its position, last two good positions and rotation) into
    ``walk`` (``save``) or back from it."""
    p, p1, p2, rot = state[0], state[1], state[2], state[3]
    for q in range(3):
        if save:
            walk[W_CHAIN + q], walk[W_CHAIN + 3 + q], walk[W_CHAIN + 6 + q] = p[q], p1[q], p2[q]
        else:
            p[q], p1[q], p2[q] = walk[W_CHAIN + q], walk[W_CHAIN + 3 + q], walk[W_CHAIN + 6 + q]
    for q in range(9):
        if save:
            walk[W_CHAIN + 9 + q] = rot[q]
        else:
            rot[q] = walk[W_CHAIN + 9 + q]


@numba.njit(cache=True, error_model="numpy")
def walk_steps(
    legs, prof, duration, grid, params, torque, model, body, limit, no_load, walk, end_pose, out, budget
):
    """:func:`verify`'s walk of a plan, resumed where ``walk`` (:func:`walk_start`) stands, for up to about
    ``budget`` samples.

    It stops before the next chain row once ``budget`` samples (chain rows
    and torque samples) are done in this call, so that one call does at most
    ``budget`` samples plus the torque samples of one row (at most one per
    phase switch and the row's own), and leaves in ``walk`` all the next
    call needs: split over calls, the walk does the same arithmetic as in
    one.

    Returns ``(done, first_bad, code, t_bad, sign, tq_code, tq_k)``: ``done``
    False when the budget ran out first (the rest as for a plan that passes
    so far), else :func:`verify`'s outcome.
    """
    coarse_h, bow, step = grid[0], grid[1], grid[2]
    tol, sample_tol = params[_kc.P_TOL], params[_kc.P_SAMPLE_TOL]
    n_coarse, big_h = _coarse_grid(duration, coarse_h)
    p_prev = np.empty(6)
    p = np.empty(6)
    for d in range(6):
        p_prev[d] = walk[W_PPREV + d]
        p[d] = walk[W_P + d]
    state = _kc.chain_start(end_pose)  # its arrays; the lasting items come from walk
    _chain_state(state, walk, False)
    hist = walk[W_HIST : W_HIST + 18].copy()
    switches = walk[W_SW : W_SW + int(walk[W_NSW])].copy()
    w = _torque_scratch()
    theta = np.empty(6)
    pose = np.empty(6)
    flat = no_load[0] == 0.0  # not the literal True: _torque_at would be compiled for it too
    for i in range(1, 6):
        flat = flat and no_load[i] == 0.0
    j = int(walk[W_J])
    pieces = int(walk[W_PIECES])
    piece = int(walk[W_PIECE])
    s = np.int64(walk[W_S])  # chain rows so far (int64, as chain_row's other callers pass it)
    k = int(walk[W_K])  # torque samples so far
    q = int(walk[W_Q])  # the next phase switch
    last = walk[W_LAST]  # time of the last torque sample
    t_prev = walk[W_TPREV]
    sign = walk[W_SIGN]
    work = 0
    while j <= n_coarse:
        if work >= budget:
            walk[W_J], walk[W_PIECES], walk[W_PIECE] = j, pieces, piece
            walk[W_S], walk[W_K], walk[W_Q], walk[W_LAST] = s, k, q, last
            walk[W_TPREV], walk[W_SIGN] = t_prev, sign
            for d in range(6):
                walk[W_PPREV + d] = p_prev[d]
                walk[W_P + d] = p[d]
            _chain_state(state, walk, True)
            for r in range(18):
                walk[W_HIST + r] = hist[r]
            return False, -1, 0, duration, sign, TQ_OK, -1
        t = duration if j == n_coarse else j * big_h
        if piece == 1:
            pieces = _pieces(prof, duration, t, p, p_prev, bow, step)
        if piece < pieces:
            ti = t_prev + (t - t_prev) * piece / pieces
            _positions(prof, duration, ti, theta)
        else:
            ti = t
            _k.copy_into(theta, p)
        final = j == n_coarse and piece == pieces
        code, sign = _kc.chain_row(legs, theta, s, tol if final else sample_tol, params, sign, state)
        if code != 0:
            return True, s, code, ti, sign, TQ_OK, -1
        s += 1
        work += 1
        if torque:
            _kc.chain_pose(state, pose)
            # the union of the samples and the phase switches in (t_prev, ti], in order, each once
            while True:
                if q < switches.shape[0] and switches[q] <= ti:
                    tk = switches[q]
                    q += 1
                elif last != ti:
                    tk = ti
                else:
                    break
                if tk == last:
                    continue
                tq = _torque_at(
                    legs, model, body, prof, duration, tk, pose, tk == ti, limit, no_load, flat, out, w, hist
                )
                if tq != TQ_OK:
                    return True, -1, 0, duration, sign, tq, k
                last = tk
                k += 1
                work += 1
        piece += 1
        if piece > pieces:
            t_prev = t
            _k.copy_into(p_prev, p)
            j += 1
            piece = 1
    _kc.chain_pose(state, end_pose)
    return True, -1, 0, duration, sign, TQ_OK, -1


@numba.njit(cache=True, error_model="numpy")
def verify(
    legs, prof, duration, start, grid, pose0, params, torque, model, body, limit, no_load, end_pose, out
):
    """A candidate plan's assembly check and (``torque`` True) torque check, in time order, in one call.

    The plan is walked once, sample by sample, in time order: the samples of
    :func:`samples` (``grid`` (3,): its coarse step [s], bow and step [rad]),
    each a row of the chain (:func:`rss_plan._kernels.chain.chain_row`, from
    ``pose0`` with ``params``); with ``torque``, after each good row the drive
    torques at the samples of :func:`torque_times` in ``(t_prev, t]`` that
    row closes, the pose of each by forward kinematics from the row's pose.
    The first sample that fails, whichever check, ends the walk: a refusal
    costs at most what an acceptance does, and the work up to the failing
    sample only (one Newton solve and, with ``torque``, one inverse dynamics
    a sample). ``no_load`` (6,) holds the no-load speeds, zeros for a flat limit.
    (The walk is :func:`walk_steps` with no budget; a caller that spreads it
    over several calls gets the same outcome.)

    Returns ``(first_bad, code, t_bad, sign, tq_code, tq_k)``: the index, ConfigStatus code and time of
    the first chain row that fails (-1, 0 and the duration when none does), the determinant sign at the
    last good row, the torque check's ``TQ_*`` code and the index of its failing sample in the union (-1
    when within). ``end_pose`` (6,) gets the pose at the end of a plan that passes. ``out`` (8,) gets,
    for ``TQ_OVER``, the sample's time, the worst drive's torque, rate and capacity, and its index; for
    ``TQ_NO_POSE`` the time and the FKStatus code.
    """
    walk = np.empty(WALK_N)
    walk_start(prof, duration, start, pose0, params, torque, walk)
    _, bad, code, t_bad, sign, tq_code, tq_k = walk_steps(
        legs,
        prof,
        duration,
        grid,
        params,
        torque,
        model,
        body,
        limit,
        no_load,
        walk,
        end_pose,
        out,
        WHOLE_PLAN,
    )
    return bad, code, t_bad, sign, tq_code, tq_k


@numba.njit(cache=True, error_model="numpy")
def cycle(legs, prof, duration, t, lo, hi, pose0, params, sign, out):
    """One control cycle of a verified plan: the drive state at ``t`` [s] and its assembly check.

    ``out`` (4, 6) gets the drive angles (clipped to ``[lo, hi]``: ruckig's
    rounding must not step outside an end of the range), rates and
    accelerations at ``t`` (ruckig's ``at_time``) and, when the angles
    assemble, the pose they assemble (one chain row from ``pose0`` with
    ``params``). With ``t`` < 0 the plan is over: the drive angles are
    ``out[0]`` as given (the rest it ends on) and the rates and accelerations
    zero. Returns ``(code, sign)`` as :func:`rss_plan._kernels.chain.chain_row`.
    """
    for d in range(6):
        if t < 0.0:
            out[1, d], out[2, d] = 0.0, 0.0
            continue
        out[0, d], out[1, d], out[2, d] = drive_state(prof, d, duration, t)
        if out[0, d] < lo[d]:
            out[0, d] = lo[d]
        elif out[0, d] > hi[d]:
            out[0, d] = hi[d]
    state = _kc.chain_start(pose0)
    code, sign = _kc.chain_row(legs, out[0], FIRST_ROW, params[_kc.P_TOL], params, sign, state)
    if code == 0:
        _kc.chain_pose(state, out[3])
    return code, sign
