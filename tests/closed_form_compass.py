"""An independent, hand-written compass gait: closed-form equations, its own impact law.

Goswami, Thuilot & Espiau's compass (point feet, leg mass m at b from the hip, a = l − b from
the foot, hip mass m_H) in docs/model.md's angles. Lagrange's equations, derived by hand:

    M11 θ̈1 + M12 θ̈3 − m l b sin(θ1 − θ3) θ̇3² − g (m a + (m_H + m) l) sin θ1 = 0
    M12 θ̈1 + M22 θ̈3 + m l b sin(θ1 − θ3) θ̇1² + g m b sin θ3 = 0
    M11 = m a² + (m_H + m) l²,  M12 = −m l b cos(θ1 − θ3),  M22 = m b²

Heel strike by conservation of angular momentum (of the whole walker about the new contact,
and of the trailing leg about the hip), not by eq. 6, so nothing but the integrator's
Butcher tableau is shared with pdwctl's engine. The tests use it as an oracle; the
benchmark uses it as the "hand-written compiled integrator of the same equations".
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pdwctl.walker.integrator import E3, E5, N_EXT, N_INTERP, N_STAGES, A, B, D

# parameters: m, m_H, l, b, g, γ
M, MH, L, BB, G, GAM = range(6)


@njit(cache=True)
def rhs(y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    m, mh, l, b, g = p[M], p[MH], p[L], p[BB], p[G]
    a = l - b
    th1, th3, w1, w3 = y[0], y[1], y[2], y[3]
    dl = th1 - th3
    m11 = m * a * a + (mh + m) * l * l
    m12 = -m * l * b * np.cos(dl)
    m22 = m * b * b
    r1 = m * l * b * np.sin(dl) * w3 * w3 + g * (m * a + (mh + m) * l) * np.sin(th1)
    r2 = -m * l * b * np.sin(dl) * w1 * w1 - g * m * b * np.sin(th3)
    det = m11 * m22 - m12 * m12
    out[0] = w1
    out[1] = w3
    out[2] = (m22 * r1 - m12 * r2) / det
    out[3] = (m11 * r2 - m12 * r1) / det


@njit(cache=True)
def guard(y: np.ndarray, p: np.ndarray) -> float:
    """Swing foot height above the slope, l (cos(θ1 + γ) − cos(θ3 + γ))."""
    return p[L] * (np.cos(y[0] + p[GAM]) - np.cos(y[1] + p[GAM]))


@njit(cache=True)
def _about(px: float, py: float, pts: np.ndarray) -> float:
    """Σ m (r − P) × v over rows (m, x, y, vx, vy)."""
    total = 0.0
    for i in range(pts.shape[0]):
        total += pts[i, 0] * ((pts[i, 1] - px) * pts[i, 4] - (pts[i, 2] - py) * pts[i, 3])
    return total


@njit(cache=True)
def _points(th1: float, th3: float, w1: float, w3: float, p: np.ndarray) -> np.ndarray:
    """The three point masses standing on a stance foot at the origin: stance, hip, swing."""
    m, mh, l, b = p[M], p[MH], p[L], p[BB]
    a = l - b
    pts = np.empty((3, 5))
    hx, hy = -l * np.sin(th1), l * np.cos(th1)
    vx, vy = -l * np.cos(th1) * w1, -l * np.sin(th1) * w1
    pts[0] = (m, -a * np.sin(th1), a * np.cos(th1), -a * np.cos(th1) * w1, -a * np.sin(th1) * w1)
    pts[1] = (mh, hx, hy, vx, vy)
    pts[2] = (
        m,
        hx + b * np.sin(th3),
        hy - b * np.cos(th3),
        vx + b * np.cos(th3) * w3,
        vy + b * np.sin(th3) * w3,
    )
    return pts


@njit(cache=True)
def heel_strike(y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Post-impact state in the new labels (new θ1 = old θ3, new θ3 = old θ1).

    Conserved through the impact: the walker's angular momentum about the new contact, and
    the trailing leg's about the hip (the only impulses on it act there).
    """
    l = p[L]
    th1, th3 = y[0], y[1]
    pre = _points(th1, th3, y[2], y[3], p)
    fx, fy = pre[1, 1] + l * np.sin(th3), pre[1, 2] - l * np.cos(th3)
    target = np.array([_about(fx, fy, pre), _about(pre[1, 1], pre[1, 2], pre[0:1])])
    cols = np.zeros((2, 2))
    for k in range(2):
        post = _points(th3, th1, 1.0 - k, float(k), p)
        cols[0, k] = _about(0.0, 0.0, post)
        cols[1, k] = _about(post[1, 1], post[1, 2], post[2:3])
    uv = np.linalg.solve(cols, target)
    return np.array([th3, th1, uv[0], uv[1]])


@njit(cache=True)
def _step_to(
    y0: np.ndarray, p: np.ndarray, which: int, rtol: float, atol: float, max_step: float
) -> tuple[float, np.ndarray]:
    """Integrate from t = 0 until guard ``which`` turns negative (0: θ1 − θ3, 1: foot height)."""
    n = 4
    k = np.zeros((N_EXT, n))
    ys = np.empty(n)
    y = y0.copy()
    t = 0.0
    h = 1e-3
    rhs(y, p, k[0])
    g_old = y[0] - y[1] if which == 0 else guard(y, p)
    y_new = np.empty(n)
    while True:
        for s in range(1, N_STAGES):
            for i in range(n):
                acc = y[i]
                for j in range(s):
                    acc += A[s, j] * h * k[j, i]
                ys[i] = acc
            rhs(ys, p, k[s])
        for i in range(n):
            acc = y[i]
            for j in range(N_STAGES):
                acc += B[j] * h * k[j, i]
            y_new[i] = acc
        rhs(y_new, p, k[N_STAGES])
        e5 = 0.0
        e3 = 0.0
        for i in range(n):
            sc = atol + max(abs(y[i]), abs(y_new[i])) * rtol
            a5 = 0.0
            a3 = 0.0
            for j in range(N_STAGES + 1):
                a5 += E5[j] * k[j, i]
                a3 += E3[j] * k[j, i]
            e5 += (a5 / sc) ** 2
            e3 += (a3 / sc) ** 2
        err = h * e5 / np.sqrt((e5 + 0.01 * e3) * n) if e5 + e3 > 0 else 0.0
        if err > 1.0:
            h *= max(0.2, 0.9 * err ** (-1 / 8))
            continue
        g_new = y_new[0] - y_new[1] if which == 0 else guard(y_new, p)
        if g_old >= 0.0 > g_new:
            # dense output (three extra stages) and bisection on it
            for s in range(N_STAGES + 1, N_EXT):
                ys[:] = y
                for j in range(s):
                    ys += (A[s, j] * h) * k[j]
                rhs(ys, p, k[s])
            fc = np.zeros((N_INTERP, n))
            dy = y_new - y
            fc[0] = dy
            fc[1] = h * k[0] - dy
            fc[2] = 2 * dy - h * (k[N_STAGES] + k[0])
            for r in range(4):
                for j in range(N_EXT):
                    fc[3 + r] += (D[r, j] * h) * k[j]
            lo, hi = 0.0, 1.0
            yx = y_new
            for _ in range(60):
                x = 0.5 * (lo + hi)
                yx = np.zeros(n)
                for idx in range(N_INTERP):
                    yx += fc[N_INTERP - 1 - idx]
                    yx *= x if idx % 2 == 0 else 1 - x
                yx += y
                gx = yx[0] - yx[1] if which == 0 else guard(yx, p)
                if gx < 0:
                    hi = x
                else:
                    lo = x
            return t + hi * h, yx.copy()
        t += h
        y[:] = y_new
        k[0] = k[N_STAGES]
        g_old = g_new
        h = min(max_step, h * min(10.0, 0.9 * err ** (-1 / 8) if err > 0 else 10.0))


@njit(cache=True)
def walk_step(
    y0: np.ndarray, p: np.ndarray, rtol: float, atol: float, max_step: float
) -> tuple[float, np.ndarray]:
    """One step: to mid-stance, then to heel strike, then the impact. Returns (period, s⁺)."""
    t1, ym = _step_to(y0, p, 0, rtol, atol, max_step)
    t2, yc = _step_to(ym, p, 1, rtol, atol, max_step)
    return t1 + t2, heel_strike(yc, p)


def goswami_parameters(slope: float = 0.05236) -> np.ndarray:
    """Goswami's compass: m = 5 kg, m_H = 10 kg, l = 1 m, b = 0.5 m, g = 9.8."""
    return np.array([5.0, 10.0, 1.0, 0.5, 9.8, slope])
