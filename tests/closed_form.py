"""Independent closed forms of the point-mass compass biped (papers' formulas), for tests only.

Angles are the papers': theta = (stance, swing), each the direction from the leg's foot to the hip,
measured from the ground normal, positive leaning forward. Parameters m, mH, l, a (foot to leg
mass), b = l - a (hip to leg mass).
"""

import numpy as np


def compass_M_C_G(th, dth, m, mH, l, a, b, g):
    """Hao et al. Eqs. (23)-(25): M(θ), N(θ, θ̇), G(θ) with M θ̈ + N θ̇ + G = C u."""
    t1, t2 = th
    c = np.cos(t1 - t2)
    s = np.sin(t1 - t2)
    M = np.array([[mH * l**2 + m * a**2 + m * l**2, -m * l * b * c], [-m * l * b * c, m * b**2]])
    N = np.array([[0.0, -m * l * b * dth[1] * s], [m * l * b * dth[0] * s, 0.0]])
    G = np.array([-(mH * l + m * (a + l)) * g * np.sin(t1), m * g * b * np.sin(t2)])
    return M, N, G


def compass_accel(th, dth, u, m, mH, l, a, b, g):
    """θ̈ from Hao Eq. (22) with C = [[1, -1], [0, 1]] and u = (ankle, hip)."""
    M, N, G = compass_M_C_G(th, dth, m, mH, l, a, b, g)
    C = np.array([[1.0, -1.0], [0.0, 1.0]])
    return np.linalg.solve(M, C @ u - N @ dth - G)


def hao_impact(th_pre, dth_pre, m, mH, l, a, b):
    """Hao et al. Eq. (37) with Eqs. (35)-(36), as printed: θ̇+ = Φ+(Γθ-)^-1 Φ-(θ-) θ̇-."""
    t1, t2 = th_pre
    Phi_m = np.array([[-m * a * b + (mH * l**2 + 2 * m * a * l) * np.cos(t2 - t1), -m * a * b], [-m * a * b, 0.0]])
    t1p, t2p = t2, t1
    cp = np.cos(t1p - t2p)
    Phi_p = np.array([[m * l * (l - b * cp) + m * a**2 + mH * l**2, m * b * (b - l * cp)], [-m * b * l * cp, m * b**2]])
    return np.linalg.solve(Phi_p, Phi_m @ dth_pre)


def momentum_impact(th_pre, dth_pre, m, mH, l, a, b):
    """Goswami et al.'s construction from point masses: angular momentum of the robot about the
    touching foot and of the trailing leg about the hip are conserved. Returns θ̇+."""

    def unit(t):
        return np.array([np.sin(t), np.cos(t)])

    def dunit(t):
        return np.array([np.cos(t), -np.sin(t)])

    def cross(r, v):  # planar moment about +y with x forward, z up
        return r[1] * v[0] - r[0] * v[1]

    t1, t2 = th_pre
    # pre-impact, stance foot at the origin
    H = l * unit(t1)
    P = H - l * unit(t2)  # touching (swing) foot
    r_st, r_sw = a * unit(t1), H - b * unit(t2)

    def pre_velocities(w1, w2):
        vH = l * w1 * dunit(t1)
        return vH, a * w1 * dunit(t1), vH - b * w2 * dunit(t2)

    def post_velocities(w1, w2):  # new stance = old swing leg (angle t2), new swing = old stance (angle t1)
        vH = l * w1 * dunit(t2)
        return vH, vH - b * w2 * dunit(t1), (l - a) * w1 * dunit(t2)  # hip, old stance mass, old swing mass

    def L_foot(vH, v_oldst, v_oldsw):
        return mH * cross(H - P, vH) + m * cross(r_st - P, v_oldst) + m * cross(r_sw - P, v_oldsw)

    def L_hip_trailing(vH, v_oldst):
        return m * cross(r_st - H, v_oldst)

    vH, vst, vsw = pre_velocities(*dth_pre)
    rhs = np.array([L_foot(vH, vst, vsw), L_hip_trailing(vH, vst)])
    A = np.zeros((2, 2))
    for k in range(2):
        w = np.zeros(2)
        w[k] = 1.0
        vH, vst, vsw = post_velocities(*w)
        A[:, k] = [L_foot(vH, vst, vsw), L_hip_trailing(vH, vst)]
    return np.linalg.solve(A, rhs)


def asano_N(beta, gamma, th, m, l):
    """Asano & Luo Eq. 18 block: N(θ_H*) with Δ_N."""
    c2 = np.cos(2 * th)
    dN = m * l**2 / (1 + 2 * beta**2 + 2 * gamma - c2)
    n11 = dN * (1 + beta**2 + (2 * beta**2 - 2 * beta + 3) * gamma + gamma**2 - (1 + gamma + (beta + gamma) ** 2) * c2)
    n12 = dN * (1 - beta) * (-1 - 2 * (1 - beta) * gamma + c2) * np.cos(th)
    n22 = dN * (1 - beta) ** 2 * (1 + 2 * gamma - c2)
    return np.array([[n11, n12], [n12, n22]])


def asano_xi(beta, gamma, th):
    """Asano & Luo Eq. 23."""
    d = 1 + 2 * beta**2 + 2 * gamma - np.cos(2 * th)
    x1 = -2 * (beta * (1 - beta) - (beta + gamma) * np.cos(th)) / d
    x2 = (gamma - 2 * beta * (beta**2 + gamma) - 2 * (1 - beta) * beta * np.cos(th) + (2 * beta + gamma) * np.cos(2 * th)) / (
        (1 - beta) * d
    )
    return np.array([x1, x2])


def asano_epsilon(beta, gamma, th):
    """Asano & Luo Appendix, Eqs. A1-A3."""
    num = (
        4 * beta**2 * (beta * (beta - 1) + 1)
        + 2 * beta * gamma * (beta + 1)
        + gamma**2
        + 4 * beta * (beta - 1) * (beta + gamma) * np.cos(th)
        + gamma * (2 * beta + gamma) * np.cos(2 * th)
    )
    den = (2 + 2 * beta * (beta - 1) + gamma + 2 * (beta - 1) * np.cos(th)) * (1 + 2 * beta**2 + 2 * gamma - np.cos(2 * th))
    return num / den
