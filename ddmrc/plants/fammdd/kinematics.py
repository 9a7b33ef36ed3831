"""Kinematics of the FAMMDD's five-bar chain (T §2.5, Fig. 2.6): the wrist and the arms' mass matrix."""

import math

import numpy as np

__all__ = ["five_bar", "linkage_mass_matrix"]


def five_bar(P, beta1, beta2):
    """Elbows, wrist and forearm angles of the five-bar for absolute upper-arm angles ``beta1``, ``beta2``.

    Parameters
    ----------
    P : FammddParameters
        The arm lengths ``a`` (upper arm) and ``b`` (forearm).
    beta1, beta2 : float
        Absolute angles of the two upper arms (rad), ``beta1 > beta2``.

    Returns
    -------
    E1, E2, W : ndarray, shape (2,)
        The two elbows and the wrist in the plane (m).
    phi1, phi2 : float
        Absolute angles of the two forearms (rad).

    Notes
    -----
    T §2.5 (Fig. 2.6): the closed chain of the double SCARA; T gives no formula, this is the geometry of
    the model.
    """
    a, b = P.upper_arm_length, P.forearm_length
    E1 = a * np.array([math.cos(beta1), math.sin(beta1)])
    E2 = a * np.array([math.cos(beta2), math.sin(beta2)])
    d = E2 - E1
    dist = float(np.hypot(*d))
    mid = (E1 + E2) / 2
    h = math.sqrt(b * b - dist * dist / 4)
    n = np.array([-d[1], d[0]]) / dist          # unit normal pointing away from the main axis (beta1 > beta2)
    W = mid + h * n
    phi1 = math.atan2(W[1] - E1[1], W[0] - E1[0])
    phi2 = math.atan2(W[1] - E2[1], W[0] - E2[0])
    return E1, E2, W, phi1, phi2


def linkage_mass_matrix(P, ltilde, h=1e-6):
    """Mass matrix of the arms in the absolute upper-arm angles, at the symmetric pose ``+-l~``.

    Parameters
    ----------
    P : FammddParameters
        Lengths and masses of the arms.
    ltilde : float
        The pose ``l~`` (rad).
    h : float, optional
        Step of the central differences of the forearm coordinates (rad).

    Returns
    -------
    ndarray, shape (2, 2)
        ``[[A, B], [B, A]]`` (kg m^2).

    Notes
    -----
    Not in T: the inertia of the five-bar that sets the anti-resonance of T Fig. 2.9.
    """
    m, xc, IF = P.forearm_body()

    def coords(b1, b2):
        E1, E2, W, p1, p2 = five_bar(P, b1, b2)
        C1 = E1 + xc * np.array([math.cos(p1), math.sin(p1)])
        C2 = E2 + xc * np.array([math.cos(p2), math.sin(p2)])
        return np.array([C1[0], C1[1], p1, C2[0], C2[1], p2])

    J = np.zeros((6, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        J[:, j] = (coords(ltilde + e[0], -ltilde + e[1]) - coords(ltilde - e[0], -ltilde - e[1])) / (2 * h)
    Mb = np.diag([m, m, IF, m, m, IF])
    a = P.upper_arm_length
    return J.T @ Mb @ J + P.upper_arm_mass * a * a / 3 * np.eye(2)
