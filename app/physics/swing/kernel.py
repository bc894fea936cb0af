"""Compiled mass matrix and generalised force of the swing robot (numba).

The same equations as :meth:`app.physics.swing.robot.SwingSystem.mass_and_force_reference`, written
as explicit loops over the mass points so that numba compiles them: one evaluation is a few
microseconds instead of the ~150 us that numpy's per-call overhead costs on these small arrays
(bench/bench_swing.py).  tests/unit/test_swing.py checks the two against each other.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def mass_and_force(q, qd, la, arm_inertia, grav, mass, rho0, phi, rot2, rot3, g_fore, twist, k_el, d_el):
    """Mass matrix ``M(q)`` and force ``F(q, q')`` (no drive torques); see robot.py's docstring.

    Parameters are the club model's arrays (``ClubModel``), the arm length ``la`` (m), the arm's
    rotary inertia (kg m^2), gravity in club coordinates ``grav`` (m/s^2), and the elastic
    stiffness and damping matrices.
    """
    n = q.shape[0]
    ne = n - 3
    m = phi.shape[1]
    npts = mass.shape[0]
    big_m = np.zeros((n, n))
    force = np.zeros(n)
    beta, gamma = q[1], q[2]
    phid, betad, gammad = qd[0], qd[1], qd[2]
    sg, cg = np.sin(gamma), np.cos(gamma)
    sb, cb = np.sin(beta), np.cos(beta)
    c30, c31, c32 = 0.0, sg, cg
    ap0, ap1, ap2 = la * sb, la * cg * cb, -la * sg * cb
    wz = phid + betad
    om0, om1, om2 = gammad, wz * sg, wz * cg
    od0, od1, od2 = 0.0, gammad * wz * cg, -gammad * wz * sg
    hc = -la * phid * phid
    hc0, hc1, hc2 = hc * cb, -hc * cg * sb, hc * sg * sb
    jac = np.zeros((3, n))
    gx2 = np.zeros(m)
    gx3 = np.zeros(m)
    gd2 = np.zeros(m)
    gd3 = np.zeros(m)
    for p in range(npts):
        # Elastic part of the position and its Jacobian.
        r0, r1, r2 = rho0[p, 0], rho0[p, 1], rho0[p, 2]
        w = 0.0
        fd = 0.0
        if ne > 0:
            for i in range(m):
                s2 = 0.0
                s3 = 0.0
                t2 = 0.0
                t3 = 0.0
                for j in range(m):
                    g = g_fore[p, i, j]
                    s2 += g * q[3 + j]
                    s3 += g * q[3 + m + j]
                    t2 += g * qd[3 + j]
                    t3 += g * qd[3 + m + j]
                gx2[i] = s2
                gx3[i] = s3
                gd2[i] = t2
                gd3[i] = t3
            for i in range(m):
                w += 0.5 * (gx2[i] * q[3 + i] + gx3[i] * q[3 + m + i])
                fd += gd2[i] * qd[3 + i] + gd3[i] * qd[3 + m + i]
            r0 -= w
            for i in range(m):
                e2 = q[3 + i]
                e3 = q[3 + m + i]
                r1 += phi[p, i] * e2
                r2 += phi[p, i] * e3
                r0 += rot2[p, 0, i] * e2 + rot3[p, 0, i] * e3
                r1 += rot2[p, 1, i] * e2 + rot3[p, 1, i] * e3
                r2 += rot2[p, 2, i] * e2 + rot3[p, 2, i] * e3
            psi = q[n - 1]
            r0 += twist[p, 0] * psi
            r1 += twist[p, 1] * psi
            r2 += twist[p, 2] * psi
            for i in range(m):
                jac[0, 3 + i] = rot2[p, 0, i] - gx2[i]
                jac[1, 3 + i] = rot2[p, 1, i] + phi[p, i]
                jac[2, 3 + i] = rot2[p, 2, i]
                jac[0, 3 + m + i] = rot3[p, 0, i] - gx3[i]
                jac[1, 3 + m + i] = rot3[p, 1, i]
                jac[2, 3 + m + i] = rot3[p, 2, i] + phi[p, i]
            jac[0, n - 1] = twist[p, 0]
            jac[1, n - 1] = twist[p, 1]
            jac[2, n - 1] = twist[p, 2]
        # Rigid columns.
        x0, x1, x2 = _cross(c30, c31, c32, r0, r1, r2)
        jac[0, 0] = ap0 + x0
        jac[1, 0] = ap1 + x1
        jac[2, 0] = ap2 + x2
        jac[0, 1] = x0
        jac[1, 1] = x1
        jac[2, 1] = x2
        jac[0, 2] = 0.0
        jac[1, 2] = -r2
        jac[2, 2] = r1
        # Elastic velocity and the acceleration at q'' = 0.
        v0 = 0.0
        v1 = 0.0
        v2 = 0.0
        for k in range(3, n):
            v0 += jac[0, k] * qd[k]
            v1 += jac[1, k] * qd[k]
            v2 += jac[2, k] * qd[k]
        a0, a1, a2 = _cross(od0, od1, od2, r0, r1, r2)
        y0, y1, y2 = _cross(om0, om1, om2, r0, r1, r2)
        z0, z1, z2 = _cross(om0, om1, om2, y0, y1, y2)
        u0, u1, u2 = _cross(om0, om1, om2, v0, v1, v2)
        acc0 = hc0 + a0 + z0 + 2.0 * u0 - fd
        acc1 = hc1 + a1 + z1 + 2.0 * u1
        acc2 = hc2 + a2 + z2 + 2.0 * u2
        mp = mass[p]
        f0 = mp * (grav[0] - acc0)
        f1 = mp * (grav[1] - acc1)
        f2 = mp * (grav[2] - acc2)
        for i in range(n):
            ji0, ji1, ji2 = jac[0, i], jac[1, i], jac[2, i]
            force[i] += ji0 * f0 + ji1 * f1 + ji2 * f2
            mi0, mi1, mi2 = mp * ji0, mp * ji1, mp * ji2
            for j in range(i, n):
                big_m[i, j] += mi0 * jac[0, j] + mi1 * jac[1, j] + mi2 * jac[2, j]
    for i in range(n):
        for j in range(i + 1, n):
            big_m[j, i] = big_m[i, j]
    big_m[0, 0] += arm_inertia
    for i in range(ne):
        s = 0.0
        for j in range(ne):
            s += k_el[i, j] * q[3 + j] + d_el[i, j] * qd[3 + j]
        force[3 + i] -= s
    return big_m, force


@njit(cache=True)
def solve_partitioned(big_m, force, prescribed, qdd_prescribed):
    """Accelerations of the free joints given the prescribed ones, and every joint's torque.

    ``prescribed`` is a boolean mask; ``qdd_prescribed`` holds the prescribed accelerations (its
    other entries are ignored).  Returns ``(qdd, tau)`` where ``tau`` is the torque that each
    prescribed joint must supply (zero for the free ones, whose applied torque is in ``force``).
    """
    n = force.shape[0]
    nf = 0
    for i in range(n):
        if not prescribed[i]:
            nf += 1
    free = np.empty(nf, dtype=np.int64)
    k = 0
    for i in range(n):
        if not prescribed[i]:
            free[k] = i
            k += 1
    qdd = np.zeros(n)
    for i in range(n):
        if prescribed[i]:
            qdd[i] = qdd_prescribed[i]
    a = np.empty((nf, nf))
    b = np.empty(nf)
    for r in range(nf):
        i = free[r]
        s = force[i]
        for j in range(n):
            if prescribed[j]:
                s -= big_m[i, j] * qdd[j]
        b[r] = s
        for c in range(nf):
            a[r, c] = big_m[i, free[c]]
    x = np.linalg.solve(a, b)
    for r in range(nf):
        qdd[free[r]] = x[r]
    tau = np.zeros(n)
    for i in range(n):
        if prescribed[i]:
            s = -force[i]
            for j in range(n):
                s += big_m[i, j] * qdd[j]
            tau[i] = s
    return qdd, tau


@njit(cache=True)
def accelerations(q, qd, la, arm_inertia, grav, mass, rho0, phi, rot2, rot3, g_fore, twist, k_el, d_el,
                  prescribed, qdd_prescribed, tau_applied):
    """One call for :func:`mass_and_force` plus :func:`solve_partitioned` (one dispatch per evaluation).

    Returns ``(qdd, tau)``: accelerations, and the applied torques of the free joints plus the
    constraint torques of the prescribed ones.
    """
    big_m, force = mass_and_force(q, qd, la, arm_inertia, grav, mass, rho0, phi, rot2, rot3, g_fore, twist,
                                  k_el, d_el)
    force += tau_applied
    qdd, tau_p = solve_partitioned(big_m, force, prescribed, qdd_prescribed)
    return qdd, tau_p + tau_applied


@njit(cache=True)
def face_centre_x(q, r_plane, hub, la, lf, tip_phi, tip_slope, g_tip, fc):
    """World x (toward the target) of the face centre: the impact event's coordinate, m."""
    m = tip_phi.shape[0]
    phi, beta, gamma = q[0], q[1], q[2]
    th = phi + beta
    ct, st = np.cos(th), np.sin(th)
    cgm, sgm = np.cos(gamma), np.sin(gamma)
    # Tip position and rotation in club coordinates.
    p0 = lf
    p1 = 0.0
    p2 = 0.0
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    if q.shape[0] > 3:
        w = 0.0
        for i in range(m):
            for j in range(m):
                w += 0.5 * g_tip[i, j] * (q[3 + i] * q[3 + j] + q[3 + m + i] * q[3 + m + j])
            p1 += tip_phi[i] * q[3 + i]
            p2 += tip_phi[i] * q[3 + m + i]
            t1 -= tip_slope[i] * q[3 + m + i]
            t2 += tip_slope[i] * q[3 + i]
        p0 -= w
        t0 = q[q.shape[0] - 1]
    c0, c1, c2 = _cross(t0, t1, t2, fc[0], fc[1], fc[2])
    r0 = p0 + fc[0] + c0
    r1 = p1 + fc[1] + c1
    r2 = p2 + fc[2] + c2
    # C -> plane coordinates: Rz(th) Rx(gamma).
    y1 = cgm * r1 - sgm * r2
    y2 = sgm * r1 + cgm * r2
    x0 = ct * r0 - st * y1
    x1 = st * r0 + ct * y1
    hx0 = la * np.cos(phi)
    hx1 = la * np.sin(phi)
    return hub[0] + r_plane[0, 0] * (x0 + hx0) + r_plane[0, 1] * (x1 + hx1) + r_plane[0, 2] * y2
