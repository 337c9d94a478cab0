r"""Geometry of a uniform-depth bed in rolling mode (paper Section 2, Figs. 1-2).

Symbols and units
-----------------
::

    R      cylinder radius [m]
    h      bed depth, measured from the wall at the deepest point to the free surface [m]
    d      distance of the free surface (a chord of the cross-section) from the axis, d = R - h [m]
    W      half-chord of the free surface, W = sqrt(2 R h - h^2) = sqrt(R^2 - d^2) [m]
    phi    half-angle of the bed segment seen from the axis (Fig. 1) [rad]
    beta   inclination of the cylinder axis to the horizontal [degree]
    gamma  dynamic angle of repose, the steepest slope of the bed surface [degree]
    psi    angle of the free surface to the horizontal in a cross-section [degree]
    alpha  angle between the avalanche path and the transverse direction (Fig. 2) [rad]
    w      distance in the bed surface from its centre line (w1 at A, w2 at B) [m]
    n      rotation speed [rev/s]; Omega = 2 pi n [rad/s]
    fill   fraction of the cross-section occupied by the bed [1]

Equations
---------
::

    (3)  cos psi   = cos gamma / cos beta
    (4)  fill      = (phi - sin phi cos phi) / pi
    (5)  phi       = arccos(1 - h / R)
    (6)  tan alpha = sin beta / sqrt(sin^2 gamma - sin^2 beta)
    (7)  Delta z   = tan alpha (w1 + w2)
    (9)  p(w2)     = 2 w2 / W^2            on [0, W]  (the paper prints R^2 - h^2; normalising the
                                            flux density p(w) ~ n w of Eq. 8 on [0, W] gives W^2)
    (10) r         = sqrt((R - h)^2 + w2^2)
    (11) p(r)      = 2 r / (2 R h - h^2)    on [R - h, R]

A particle on the circle of radius r (d < r <= R) spends, per passage through the
bed, the time the rigid rotation needs to sweep the arc of that circle below the
chord: the arc subtends 2 atan2(w, d) with w = sqrt(r^2 - d^2), so

     T(w) = 2 atan2(w, d) / Omega = atan2(w, d) / (pi n)          [s]

which equals 1 / (2 n) (half a revolution) for every w when fill = 0.5 (d = 0).
The Froude number Fr = Omega^2 R / g; rolling mode is expected for 1e-4 < Fr < 1e-2
(Mellmann 2001, quoted by the paper).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from rotdisp.paper import G
from rotdisp.validation import check_range

#: range of the Froude number where the rolling mode is expected (paper, after Eq. 12)
FROUDE_ROLLING = (1e-4, 1e-2)
#: fills this model covers: the bed segment must not contain the axis (d >= 0)
FILL_MAX = 0.5


def psi(beta: float, gamma: float) -> float:
    """Angle of the free surface to the horizontal in a cross-section [degree], Eq. 3.

    Written as tan psi = sqrt(sin(gamma - beta) sin(gamma + beta)) / cos gamma, the same angle as
    arccos(cos gamma / cos beta) but without arccos's loss of digits near 1 (small angles).
    """
    b, g = _angles(beta, gamma)
    return math.degrees(math.atan2(math.sqrt(math.sin(g - b) * math.sin(g + b)), math.cos(g)))


def gamma_from_psi(beta, psi_):
    """Inverse of Eq. 3: the angle of repose [degree] from the cross-sectional surface angle [degree].

    cos gamma = cos psi cos beta, evaluated as gamma = atan2(sqrt(sin^2 psi + sin^2 beta cos^2 psi),
    cos psi cos beta) (well conditioned at small angles). Takes scalars or arrays (broadcast).
    """
    b = np.radians(_check_angles("beta", beta, 0.0))
    p = np.radians(_check_angles("psi", psi_, 0.0))
    out = np.degrees(np.arctan2(np.hypot(np.sin(p), np.sin(b) * np.cos(p)), np.cos(p) * np.cos(b)))
    return float(out) if out.ndim == 0 else out


def _check_angles(name: str, value, lo: float):
    """``value`` (scalar or array) as a float array after checking lo <= value < 90 degree."""
    x = np.asarray(value, dtype=np.float64)
    if x.ndim == 0:
        check_range(name, float(x), lo, 90.0, hi_open=True, unit="degree")
    elif not np.all(np.isfinite(x) & (x >= lo) & (x < 90.0)):
        bad = x[~(np.isfinite(x) & (x >= lo) & (x < 90.0))][0]
        raise ValueError(f"{name} = {bad!r} degree is outside the allowed range [{lo:g}, 90) degree")
    return x


def tan_alpha(beta: float, gamma: float) -> float:
    """Tangent of the avalanche angle alpha [1], Eq. 6 (Pickering et al. 1951)."""
    b, g = _angles(beta, gamma)
    return math.sin(b) / math.sqrt(math.sin(g) ** 2 - math.sin(b) ** 2)


def axial_step(w1, w2, beta: float, gamma: float):
    """Axial distance travelled in one avalanche from A (w1) to B (w2) [m], Eq. 7."""
    return tan_alpha(beta, gamma) * (np.asarray(w1) + np.asarray(w2))


def fill_from_phi(phi: float) -> float:
    """Eq. 4: fill [1] from the half-angle phi [rad] of the bed segment.

    phi - sin phi cos phi = x/2 - sin(x)/2 with x = 2 phi; for small phi the
    difference cancels, so it is summed as the series sum_k>=1 (-1)^(k+1) x^(2k+1) / (2 (2k+1)!)
    (full relative precision down to phi -> 0).
    """
    if phi > 0.5:
        return (phi - math.sin(phi) * math.cos(phi)) / math.pi
    x = 2.0 * phi
    term, total = x**3 / 12.0, 0.0
    for k in range(1, 12):  # |term| ratio <= 1 / ((2k+2)(2k+3)) < 0.05: 12 terms reach 1e-17
        total += term
        term *= -x * x / ((2 * k + 2) * (2 * k + 3))
    return total / math.pi


def fill_from_depth(h: float, radius: float) -> float:
    """Eqs. 4-5: fill [1] of a bed of depth ``h`` [m] in a cylinder of radius ``radius`` [m]."""
    check_range("radius", radius, 0.0, lo_open=True, unit="m")
    check_range("h", h, 0.0, 2.0 * radius, unit="m")
    if h == radius:  # exactly half full (phi = pi/2 would round to 0.5 + 1 ulp)
        return FILL_MAX
    return fill_from_phi(phi_from_depth(h, radius))


def fill_from_chord(a, s, radius: float):
    """Eqs. 4-5 for the bed below the straight free surface y = a + s x of a cross-section [1].

    The chord's signed distance below the axis gives the depth h = R + a / sqrt(1 + s^2) [m]
    (clipped to [0, 2R]); ``a`` [m] and the slope ``s`` [1] may be arrays (broadcast).
    """
    check_range("radius", radius, 0.0, lo_open=True, unit="m")
    h = np.clip(
        radius + np.asarray(a, dtype=np.float64) / np.sqrt(1.0 + np.asarray(s, dtype=np.float64) ** 2),
        0.0,
        2.0 * radius,
    )
    out = np.array([fill_from_depth(float(x), radius) for x in h.ravel()]).reshape(h.shape)
    return float(out) if out.ndim == 0 else out


def depth_from_fill(fill: float, radius: float) -> float:
    """Inverse of Eqs. 4-5: bed depth h [m] for ``fill`` in (0, 0.5], to a relative 1e-12 in fill."""
    check_fill(fill)
    check_range("radius", radius, 0.0, lo_open=True, unit="m")
    if fill == FILL_MAX:
        return float(radius)
    phi = brent_root(lambda p: fill_from_phi(p) - fill, 0.0, 0.5 * math.pi, xtol=1e-15, rtol=1e-15, maxiter=200)
    return 2.0 * radius * math.sin(0.5 * phi) ** 2  # = R (1 - cos phi), Eq. 5, without cancellation


def brent_root(f, a: float, b: float, *, xtol: float, rtol: float, maxiter: int) -> float:
    """A root of ``f`` in [a, b] (``f(a)``, ``f(b)`` of opposite signs) by Brent's method: inverse
    quadratic interpolation, secant steps and bisection (R. P. Brent, Algorithms for Minimization
    without Derivatives, 1973, ch. 4), the steps in the order of ``scipy.optimize.brentq``, so that it
    returns the same float (tests/test_geometry.py checks it bit for bit) without importing
    scipy.optimize, which costs ~0.4 s in every process that only needs a bed depth (a Monte Carlo
    job, the workflow's planning). Converged when the bracket is below xtol + rtol |x|;
    ``RuntimeError`` after ``maxiter`` steps, ``ValueError`` if f(a), f(b) have one sign."""
    x_pre, x_cur = float(a), float(b)
    f_pre, f_cur = float(f(x_pre)), float(f(x_cur))
    if f_pre == 0.0:
        return x_pre
    if f_cur == 0.0:
        return x_cur
    if math.copysign(1.0, f_pre) == math.copysign(1.0, f_cur):
        raise ValueError(f"brent_root: f({a!r}) and f({b!r}) have the same sign: no bracketed root")
    x_blk = f_blk = s_pre = s_cur = 0.0
    for _ in range(maxiter):
        if f_pre != 0.0 and f_cur != 0.0 and math.copysign(1.0, f_pre) != math.copysign(1.0, f_cur):
            x_blk, f_blk = x_pre, f_pre  # the bracket's other end
            s_pre = s_cur = x_cur - x_pre
        if abs(f_blk) < abs(f_cur):  # the best estimate is x_cur
            x_pre, x_cur, x_blk = x_cur, x_blk, x_cur
            f_pre, f_cur, f_blk = f_cur, f_blk, f_cur
        delta = (xtol + rtol * abs(x_cur)) / 2
        s_bis = (x_blk - x_cur) / 2
        if f_cur == 0.0 or abs(s_bis) < delta:
            return x_cur
        if abs(s_pre) > delta and abs(f_cur) < abs(f_pre):
            if x_pre == x_blk:  # secant (linear interpolation)
                s_try = -f_cur * (x_cur - x_pre) / (f_cur - f_pre)
            else:  # inverse quadratic interpolation
                d_pre = (f_pre - f_cur) / (x_pre - x_cur)
                d_blk = (f_blk - f_cur) / (x_blk - x_cur)
                s_try = -f_cur * (f_blk * d_blk - f_pre * d_pre) / (d_blk * d_pre * (f_blk - f_pre))
            bound = abs(s_pre) if abs(s_pre) < 3 * abs(s_bis) - delta else 3 * abs(s_bis) - delta
            s_pre, s_cur = (s_cur, s_try) if 2 * abs(s_try) < bound else (s_bis, s_bis)
        else:
            s_pre = s_cur = s_bis  # bisection
        x_pre, f_pre = x_cur, f_cur
        x_cur += s_cur if abs(s_cur) > delta else (delta if s_bis > 0 else -delta)
        f_cur = float(f(x_cur))
    raise RuntimeError(f"brent_root: no convergence in maxiter = {maxiter} steps")


def phi_from_depth(h: float, radius: float) -> float:
    """Eq. 5: phi = arccos(1 - h/R) [rad], evaluated as 2 asin(sqrt(h / 2R)) (no cancellation at small h)."""
    return 2.0 * math.asin(math.sqrt(min(h / (2.0 * radius), 1.0)))


def half_chord(h: float, radius: float) -> float:
    """Half-width W of the free surface [m]: W = sqrt(2 R h - h^2)."""
    return math.sqrt(max(2.0 * radius * h - h * h, 0.0))


def landing_pdf(w2, W: float):
    """Eq. 9 normalised on [0, W]: density of the landing distance w2 [1/m]."""
    w2 = np.asarray(w2, dtype=float)
    return np.where((w2 >= 0) & (w2 <= W), 2.0 * w2 / W**2, 0.0)


def landing_radius(w2, h: float, radius: float):
    """Eq. 10: distance r [m] of the landing point B from the axis."""
    return np.sqrt((radius - h) ** 2 + np.asarray(w2, dtype=float) ** 2)


def landing_radius_pdf(r, h: float, radius: float):
    """Eq. 11: density of r [1/m] on [R - h, R]."""
    r = np.asarray(r, dtype=float)
    inside = (r >= radius - h) & (r <= radius)
    return np.where(inside, 2.0 * r / (2.0 * radius * h - h * h), 0.0)


def residence_time(w, h: float, radius: float, rps: float):
    """Time T(w) [s] a particle at half-chord distance ``w`` [m] spends in rigid rotation per passage."""
    return np.arctan2(np.asarray(w, dtype=float), radius - h) / (math.pi * rps)


def froude(rps: float, radius: float, g: float = G, *, warn: bool = True) -> float:
    """Froude number Fr = (2 pi n)^2 R / g [1]; warns outside the rolling-mode range 1e-4 < Fr < 1e-2."""
    check_range("rps", rps, 0.0, lo_open=True, unit="1/s")
    check_range("radius", radius, 0.0, lo_open=True, unit="m")
    fr = (2.0 * math.pi * rps) ** 2 * radius / g
    lo, hi = FROUDE_ROLLING
    if warn and not lo < fr < hi:
        warnings.warn(
            f"Froude number {fr:.3g} is outside {lo:g} < Fr < {hi:g}: the rolling mode "
            "(flat bed surface) assumed by the model is not expected",
            RuntimeWarning,
            stacklevel=2,
        )
    return fr


def check_fill(fill: float) -> float:
    """Validate fill in (0, 0.5]: above one half the bed segment contains the axis."""
    return check_range("fill", fill, 0.0, FILL_MAX, lo_open=True)


def _angles(beta: float, gamma: float) -> tuple[float, float]:
    """Validate (beta, gamma) in degrees and return them in radians."""
    check_range("beta", beta, 0.0, 90.0, hi_open=True, unit="degree")
    check_range("gamma", gamma, 0.0, 90.0, lo_open=True, hi_open=True, unit="degree")
    b, g = math.radians(beta), math.radians(gamma)
    if math.sin(g) ** 2 - math.sin(b) ** 2 <= 0.0:
        raise ValueError(
            f"gamma = {gamma!r} degree must exceed beta = {beta!r} degree: with "
            "sin^2 gamma - sin^2 beta <= 0 the bed surface has no line of steepest descent (Eq. 6)"
        )
    return b, g
