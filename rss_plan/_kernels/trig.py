"""atan2, sin and cos for the kernels' inner loops, without branches: LLVM vectorises a loop of
their inlined twins.

Private. The C library's ``atan2``, ``sin`` and ``cos`` are calls numba
cannot inline or vectorise, at about 40 ns each on the machines rss_plan is
measured on: six ``atan2`` and three ``sin``/``cos`` pairs were two thirds
of a batch IK pose. Here every case is a select, not a branch:

Each of :func:`atan2`, :func:`sincos` and :func:`sincos_fix` is a called
kernel (compiled once: inlined into every kernel that rotates a pose, they
made those kernels compile twice as long) with an inlined twin
(``atan2_inline`` ...) for the batch IK's loops, which vectorise.

- :func:`atan2` is FreeBSD msun's (Sun's fdlibm) ``s_atan.c`` of
  ``min(|x|, |y|) / max(|x|, |y|)``, with one division, then put in its
  octant; zeros and their signs, infinities and NaN give the C standard's
  values;
- :func:`sincos` is FreeBSD msun's (Sun's fdlibm) ``k_sin.c`` and
  ``k_cos.c`` after the medium case of ``e_rem_pio2.c`` (three rounds of
  Cody-Waite reduction by pi/2), valid for ``|t| < 2^19 pi/2`` (about
  8.2e5 rad); :func:`sincos_fix` passes larger angles to the C library.

The error is below two units in the last place (atan2: 1.6 measured; sin
and cos: 0.8), not bit-identical to glibc's, which is correctly rounded
more often. Every kernel calls these same functions, with no fused
multiply-add (numba does not contract without ``fastmath``), so scalar and
vectorised code agree bit for bit, and so do the kernels with one another
(the zone with the IK, the streamer with the core).

Examples
--------
>>> import math
>>> abs(atan2(1.0, -2.0) - math.atan2(1.0, -2.0)) <= 4.5e-16
True
>>> s, c = sincos(0.3)
>>> abs(s - math.sin(0.3)) <= 5.6e-17 and abs(c - math.cos(0.3)) <= 1.2e-16
True
>>> atan2(-0.0, -1.0) == -math.pi, atan2(0.0, 0.0)
(True, 0.0)
"""

from __future__ import annotations

import math
import types

import numba

from .jit import inlined

_called = numba.njit(cache=True, error_model="numpy")


def _inlined_twin(func):
    """``func`` under the name ``<name>_inline``, inlined into its callers (:data:`.jit.inlined`), beside
    ``func`` called.

    The two are the same arithmetic, so they agree bit for bit. Calls keep
    every kernel that uses these functions small to compile; the inlined
    twin is for the batch loops that LLVM vectorises (:mod:`.ik`).
    """
    twin = types.FunctionType(func.__code__, func.__globals__, func.__name__ + "_inline", func.__defaults__)
    twin.__qualname__ = func.__qualname__ + "_inline"
    twin.__doc__ = func.__doc__
    return inlined(twin)


# s_atan.c: atan(hi + lo) at 1/2 and 1, and the odd polynomial's coefficients (for |u| <= 7/16)
ATAN_HALF_HI, ATAN_HALF_LO = 4.63647609000806093515e-01, 2.26987774529616870924e-17
ATAN_ONE_HI, ATAN_ONE_LO = 7.85398163397448278999e-01, 3.06161699786838301793e-17
AT0, AT1, AT2 = 3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01
AT3, AT4, AT5 = -1.11111104054623557880e-01, 9.09088713343650656196e-02, -7.69187620504482999495e-02
AT6, AT7, AT8 = 6.66107313738753120669e-02, -5.83357013379057348645e-02, 4.97687799461593236017e-02
AT9, AT10 = -3.65315727442169155270e-02, 1.62858201153657823623e-02
MOREBITS = 6.123233995736765886130e-17  # pi/2 - float(pi/2)
PIO2, PI = 1.5707963267948966192, 3.1415926535897931160

# k_sin.c, k_cos.c
S1, S2, S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
S4, S5, S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
C1, C2, C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
C4, C5, C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11

# e_rem_pio2.c: 2/pi, and pi/2 in three pieces of 33 bits, each with the tail after it
INV_PIO2 = 6.36619772367581382433e-01
PIO2_1 = 1.57079632673412561417e00
PIO2_2, PIO2_2T = 6.07710050630396597660e-11, 2.02226624879595063154e-21
PIO2_3, PIO2_3T = 2.02226624871116645580e-21, 8.47842766036889956997e-32
REDUCE_MAX = 2.0**19 * PIO2  # the medium case's range


@_called
def atan2(y, x):
    """atan2(y, x) [rad] in [-pi, pi], with the C standard's values at zeros, infinities and NaN.

    ``atan(t)`` of ``t = min(|x|, |y|) / max(|x|, |y|)`` in [0, 1] is
    ``s_atan.c``'s: its polynomial on [0, 7/16], and on [7/16, 11/16] and
    [11/16, 1] that polynomial at (2t - 1) / (2 + t) and (t - 1) / (t + 1)
    plus atan(1/2) and pi/4. Each is one division of selected terms.
    """
    ax, ay = abs(x), abs(y)
    swap = ay > ax
    hi = ay if swap else ax
    lo = ax if swap else ay
    # exact powers of two keep 2 hi + lo from overflowing and subnormals from losing bits
    scale = 2.0**-600 if hi > 2.0**500 else (2.0**600 if hi < 2.0**-500 else 1.0)
    hi, lo = hi * scale, lo * scale
    near_half = 16.0 * lo >= 7.0 * hi and hi > 0.0
    near_one = 16.0 * lo >= 11.0 * hi
    num = (lo - hi if near_one else 2.0 * lo - hi) if near_half else lo
    den = (lo + hi if near_one else 2.0 * hi + lo) if near_half else hi
    num = 0.0 if lo == hi else num  # u = 0 for equal (pi/4), both infinite (the same) or both zero (0)
    u = num / (den if den > 0.0 else 1.0)
    z = u * u
    w = z * z
    s1 = z * (AT0 + w * (AT2 + w * (AT4 + w * (AT6 + w * (AT8 + w * AT10)))))
    s2 = w * (AT1 + w * (AT3 + w * (AT5 + w * (AT7 + w * AT9))))
    base = (ATAN_ONE_HI if near_one else ATAN_HALF_HI) if near_half else 0.0
    tail = (ATAN_ONE_LO if near_one else ATAN_HALF_LO) if near_half else 0.0
    a = base - ((u * (s1 + s2) - tail) - u) if near_half else u - u * (s1 + s2)
    # the octant: a, pi/2 - a, pi/2 + a or pi - a (each with the bits of pi/2 beyond a float)
    left = math.copysign(1.0, x) < 0.0
    off = (PIO2 if swap else PI) if left else (PIO2 if swap else 0.0)
    more = (MOREBITS if swap else 2.0 * MOREBITS) if left else (MOREBITS if swap else 0.0)
    a = (off + a if swap == left else off - a) + more
    a = math.nan if (x != x or y != y) else a
    return math.copysign(a, y)


@inlined
def kernel_sin(x, y):
    """sin(x + y) for |x + y| <= about pi/4, y a tail below half an ulp of x (k_sin.c)."""
    z = x * x
    w = z * z
    r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6)
    v = z * x
    return x - ((z * (0.5 * y - v * r) - y) - v * S1)


@inlined
def kernel_cos(x, y):
    """cos(x + y) for |x + y| <= about pi/4, y a tail below half an ulp of x (k_cos.c)."""
    z = x * x
    w = z * z
    r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


@_called
def sincos(t):
    """(sin t, cos t) of an angle t [rad] with |t| < :data:`REDUCE_MAX` (NaN for inf or NaN).

    Beyond REDUCE_MAX the reduction is wrong: :func:`sincos_fix` those.
    """
    fn = math.floor(t * INV_PIO2 + 0.5)
    n = fn - 4.0 * math.floor(
        0.25 * fn
    )  # the quadrant, 0.0 to 3.0 (a float: no integer conversion to vectorise)
    # t - fn pi/2: two rounds good to 118 bits, and a third (151 bits) taken where the
    # result has cancelled more than 49 bits below t's (there the second round's error
    # term it drops is zero)
    r = t - fn * PIO2_1
    u = r
    w = fn * PIO2_2
    r = u - w
    w = fn * PIO2_2T - ((u - r) - w)
    y0 = r - w
    u = r
    w3 = fn * PIO2_3
    r3 = u - w3
    w3 = fn * PIO2_3T - ((u - r3) - w3)
    third = abs(y0) < abs(t) * 2.0**-49
    r = r3 if third else r
    w = w3 if third else w
    y0 = r - w
    y1 = (r - y0) - w
    s, c = kernel_sin(y0, y1), kernel_cos(y0, y1)
    odd = n == 1.0 or n == 3.0
    s, c = (c if odd else s), (s if odd else c)  # quadrants 1 and 3: sin is cos
    s = -s if n >= 2.0 else s
    c = -c if (n == 1.0 or n == 2.0) else c
    return s, c


@_called
def sincos_fix(t, s, c):
    """(s, c) from :func:`sincos`, or the C library's sin and cos where |t| >= REDUCE_MAX (finite)."""
    if abs(t) >= REDUCE_MAX and abs(t) < math.inf:
        return math.sin(t), math.cos(t)
    return s, c


atan2_inline = _inlined_twin(atan2.py_func)
sincos_inline = _inlined_twin(sincos.py_func)
sincos_fix_inline = _inlined_twin(sincos_fix.py_func)


@_called
def sin_cos(t):
    """(sin t, cos t) of any angle t [rad]: :func:`sincos`, then :func:`sincos_fix` (for scalar code)."""
    s, c = sincos_inline(t)
    return sincos_fix_inline(t, s, c)
