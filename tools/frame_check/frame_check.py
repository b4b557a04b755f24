#!/usr/bin/env python3
"""Independent frame code for the `seed-2015` mechanism of MODEL.md (home pose).

Built from /work/shared/design/MODEL.md alone (kedopt's mechanism code was not read), as a
held-out check of kedopt's whole KED model. It differs from kedopt in every step that can
differ:

* beam stiffness: the inverse of the element's cantilever flexibility (node 1 clamped,
  unit loads at node 2), spread to both nodes by the element's rigid-body equilibrium
  matrix; with shear the flexibility gains `L / (kappa G A)`;
* beam mass: the kinetic energy of the exact static deflection shapes of the element
  (solved numerically from the homogeneous static Timoshenko equations for each unit nodal
  value, not taken from a formula), integrated by Gauss-Legendre quadrature, including the
  rotary inertia `rho I` of the sections for Timoshenko theory; Euler-Bernoulli is the
  same with `1 / (kappa G A) = 0` and no rotary inertia, i.e. the Hermite cubics;
* joints: the constraint matrix C (C u = 0) of every clamp, bearing, revolute, spherical and
  articulated joint, reduced by an orthonormal basis Z of its null space (SVD), not by
  master/slave elimination; `--joints penalty` instead adds stiff penalty springs
  `k C' C` to the unreduced system, to show the null space result is the limit k -> inf.

Run `python frame_check.py --help`. Only numpy and scipy are needed.
"""

import argparse
import sys

import numpy as np
import scipy.linalg as sla

# --------------------------------------------------------------------------------------
# Design (MODEL.md Sect. 2, the defaults are Table 1)
# --------------------------------------------------------------------------------------

DEFAULTS = {
    "r1": 0.06,
    "r2": 0.0625,
    "l_ab": 0.1675,
    "a_arm.w": 0.014, "a_arm.h": 0.070,       # A e1/e4, width along y
    "a_base.w": 0.023, "a_base.h": 0.055,     # A e2/e3, width along y
    "a_post.w": 0.036, "a_post.h": 0.070,     # A e5, width along y
    "a_cross.w": 0.047, "a_cross.h": 0.060,   # A e6/e7, width along x
    "b_short.w": 0.015, "b_short.h": 0.033,   # B e1/e4/e5/e8 (length r2), width along y
    "b_long.w": 0.025, "b_long.h": 0.033,     # B e2/e3/e6/e7 (length h_B), width along x
    "link.w": 0.019, "link.h": 0.026,         # driven links
}
RHO, E, G = 7800.0, 2.06e11, 7.94e10          # Table 1 (G: 7.94e11 is a typo for steel)
C_A, C_B, H_A = 0.0175, 0.026, 0.105          # clearances and post length of seed-2015
PLATE1 = (5.4, (0.04, 0.04, 0.06))            # sub-plate I: mass, (I_u, I_v, I_w)
PLATE2 = (3.27, (0.01, 0.01, 0.03))           # sub-plate II

# MODEL.md Sect. 4: Euler-Bernoulli, one element per segment, home pose.
REFERENCE_HZ = [85.93, 109.07, 118.09, 123.94, 129.88, 249.58]
REFERENCE_MASS = {"A": 7.887, "B": 3.179, "links": 2.582, "total": 22.318}
REFERENCE_DOF = 121


def section(w, h):
    """Area, I about the width axis (local y), I about the height axis (local z), J."""
    a, b = max(w, h), min(w, h)
    j = a * b**3 * (1.0 / 3.0 - 0.21 * (b / a) * (1.0 - b**4 / (12.0 * a**4)))
    return w * h, w * h**3 / 12.0, h * w**3 / 12.0, j


# --------------------------------------------------------------------------------------
# Beam element, local axes x (axis), y (width), z = x cross y
# Local DOF: [u v w rx ry rz] at node 1, then node 2.
# --------------------------------------------------------------------------------------

def stiffness_local(L, A, Iy, Iz, J, kga):
    """Exact stiffness from the cantilever flexibility. `kga` = kappa G A (inf: no shear)."""
    sh = 0.0 if np.isinf(kga) else L / kga
    F = np.zeros((6, 6))  # tip displacement of node 2 per unit tip load, node 1 clamped
    F[0, 0] = L / (E * A)
    F[3, 3] = L / (G * J)
    # x-y plane: F_y -> v = L^3/3EIz + L/kGA, rz = L^2/2EIz; M_z -> v = L^2/2EIz, rz = L/EIz
    F[1, 1] = L**3 / (3 * E * Iz) + sh
    F[1, 5] = F[5, 1] = L**2 / (2 * E * Iz)
    F[5, 5] = L / (E * Iz)
    # x-z plane: F_z -> w = L^3/3EIy + L/kGA, ry = -L^2/2EIy (a positive w tilts the section
    # by -ry); M_y -> w = -L^2/2EIy, ry = L/EIy
    F[2, 2] = L**3 / (3 * E * Iy) + sh
    F[2, 4] = F[4, 2] = -L**2 / (2 * E * Iy)
    F[4, 4] = L / (E * Iy)
    k22 = np.linalg.inv(F)
    # Deformation of node 2 relative to the rigid motion of node 1: d = u2 - Gam u1,
    # Gam = [[I, S], [0, I]] with S r = r x (L e_x) = (0, L rz, -L ry).
    S = np.zeros((3, 3))
    S[1, 2] = L
    S[2, 1] = -L
    Gam = np.block([[np.eye(3), S], [np.zeros((3, 3)), np.eye(3)]])
    B = np.hstack([-Gam, np.eye(6)])
    return B.T @ k22 @ B


_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(6)


def plane_shapes(L, ei, kga):
    """Static shape functions of one bending plane, solved numerically.

    w = a0 + a1 x + a2 x^2 + a3 x^3, psi = b0 + b1 x + b2 x^2 with
    (kGA (w' - psi))' = 0 -> b1 = 2 a2, b2 = 3 a3 and
    EI psi'' + kGA (w' - psi) = 0 -> (6 EI / kGA) a3 + a1 - b0 = 0,
    for unit nodal values of (w1, psi1, w2, psi2). Returns a 4 x 7 coefficient array.
    """
    c = 0.0 if np.isinf(kga) else 6.0 * ei / kga
    A = np.zeros((7, 7))
    A[0, 0] = 1.0                               # w(0)
    A[1, 4] = 1.0                               # psi(0)
    A[2, 0:4] = [1.0, L, L**2, L**3]            # w(L)
    A[3, 4:7] = [1.0, L, L**2]                  # psi(L)
    A[4, [5, 2]] = [1.0, -2.0]
    A[5, [6, 3]] = [1.0, -3.0]
    A[6, [3, 1, 4]] = [c, 1.0, -1.0]
    rhs = np.zeros((7, 4))
    rhs[:4, :] = np.eye(4)
    return np.linalg.solve(A, rhs).T


def plane_mass(L, rho_a, rho_i, ei, kga):
    """Kinetic-energy matrix int rho A w w + rho I psi psi of one plane, (w1, psi1, w2, psi2)."""
    co = plane_shapes(L, ei, kga)
    m = np.zeros((4, 4))
    for xg, wg in zip(_GAUSS_X, _GAUSS_W):
        x = 0.5 * L * (xg + 1.0)
        wq = 0.5 * L * wg
        w = co[:, 0] + co[:, 1] * x + co[:, 2] * x**2 + co[:, 3] * x**3
        psi = co[:, 4] + co[:, 5] * x + co[:, 6] * x**2
        m += wq * (rho_a * np.outer(w, w) + rho_i * np.outer(psi, psi))
    return m


def mass_local(L, A, Iy, Iz, kga, rotary):
    m = np.zeros((12, 12))
    ml = RHO * A * L
    ip = RHO * (Iy + Iz) * L
    for i, j, v in [(0, 0, ml / 3), (6, 6, ml / 3), (0, 6, ml / 6),
                    (3, 3, ip / 3), (9, 9, ip / 3), (3, 9, ip / 6)]:
        m[i, j] = m[j, i] = v
    # x-y plane (v, rz): psi = rz, I_z. x-z plane (w, ry): psi = -ry, I_y.
    for idx, sgn, inertia in [([1, 5, 7, 11], [1, 1, 1, 1], Iz), ([2, 4, 8, 10], [1, -1, 1, -1], Iy)]:
        mp = plane_mass(L, RHO * A, RHO * inertia if rotary else 0.0, E * inertia, kga)
        s = np.array(sgn, dtype=float)
        m[np.ix_(idx, idx)] += mp * np.outer(s, s)
    return m


def local_axes(p1, p2, width_dir):
    d = p2 - p1
    L = np.linalg.norm(d)
    ex = d / L
    y = width_dir - ex * (ex @ width_dir)
    ey = y / np.linalg.norm(y)
    ez = np.cross(ex, ey)
    return np.vstack([ex, ey, ez]), L


def element_global(p1, p2, width_dir, w, h, theory, kappa):
    R, L = local_axes(p1, p2, width_dir)
    A, Iy, Iz, J = section(w, h)
    if theory == "timoshenko":
        kga, rotary = kappa * G * A, True
    else:
        kga, rotary = np.inf, False
    kl = stiffness_local(L, A, Iy, Iz, J, kga)
    ml = mass_local(L, A, Iy, Iz, kga, rotary)
    T = np.kron(np.eye(4), R)
    return T.T @ kl @ T, T.T @ ml @ T, RHO * A * L


# --------------------------------------------------------------------------------------
# The mechanism at the home pose
# --------------------------------------------------------------------------------------

class Model:
    def __init__(self):
        self.nodes = {}       # name -> position
        self.order = []       # entity names (nodes, then bodies), 6 DOF each
        self.segments = []    # (n1, n2, width_dir, w, h, group)
        self.bodies = {}      # name -> (mass, inertia 3x3), centred at P

    def node(self, name, p):
        self.nodes[name] = np.asarray(p, dtype=float)
        self.order.append(name)

    def body(self, name, mass, inertia):
        self.bodies[name] = (mass, np.diag(inertia))
        self.order.append(name)


def build(d):
    r1, r2, lab = d["r1"], d["r2"], d["l_ab"]
    xa, hb = r2 + C_A, r1 + C_B
    X, Y, Z = np.eye(3)
    m = Model()
    # Actuated component A (rotated by Rx(theta1) = identity at home).
    for n, p in [(11, (xa, 0, 0)), (12, (xa, 0, -H_A)), (13, (0, 0, -H_A)), (14, (-xa, 0, -H_A)),
                 (15, (-xa, 0, 0)), (16, (0, 0, 0)), (17, (0, -r1, 0)), (18, (0, r1, 0))]:
        m.node(n, p)
    sec = lambda g: (d[g + ".w"], d[g + ".h"])
    for n1, n2, g, wd in [(11, 12, "a_arm", Y), (14, 15, "a_arm", Y), (12, 13, "a_base", Y),
                          (13, 14, "a_base", Y), (13, 16, "a_post", Y), (16, 17, "a_cross", X),
                          (16, 18, "a_cross", X)]:
        m.segments.append((n1, n2, wd, *sec(g), "A"))
    # Actuated component B: the ring 21..28 in z = 0.
    for n, p in [(21, (0, hb, 0)), (22, (-r2, hb, 0)), (23, (-r2, 0, 0)), (24, (-r2, -hb, 0)),
                 (25, (0, -hb, 0)), (26, (r2, -hb, 0)), (27, (r2, 0, 0)), (28, (r2, hb, 0))]:
        m.node(n, p)
    ring = [21, 22, 23, 24, 25, 26, 27, 28, 21]
    for k in range(8):
        n1, n2 = ring[k], ring[k + 1]
        along_x = abs(m.nodes[n2][0] - m.nodes[n1][0]) > 0
        if along_x:
            m.segments.append((n1, n2, Y, *sec("b_short"), "B"))
        else:
            m.segments.append((n1, n2, X, *sec("b_long"), "B"))
    # Driven links i = 1..4 from B_i (at nodes 17, 23, 18, 27) up to A_i = B_i + l_ab e_z.
    bnode = {1: 17, 2: 23, 3: 18, 4: 27}
    for i in (1, 2, 3, 4):
        b = m.nodes[bnode[i]]
        for k, name in enumerate((10 * i + 101, 10 * i + 102, 10 * i + 103)):
            m.node(name, b + Z * lab * k / 2.0)
        wd = Y if i in (1, 3) else X
        m.segments.append((10 * i + 101, 10 * i + 102, wd, *sec("link"), "links"))
        m.segments.append((10 * i + 102, 10 * i + 103, wd, *sec("link"), "links"))
    m.body("plate1", *PLATE1)
    m.body("plate2", *PLATE2)
    # Joints: rows of C u = 0, each as a list of (entity, local dof 0..5, coefficient).
    P = np.array([0.0, 0.0, lab])
    rows = []

    def fix(e, dofs):
        for k in dofs:
            rows.append([(e, k, 1.0)])

    def vec_rows(e1, e2, base, dirs, sign2=-1.0):
        # (x_e1 - x_e2) . n = 0 for the 3-vector at dof offset base (0 translations, 3 rotations)
        for n in dirs:
            rows.append([(e1, base + k, n[k]) for k in range(3)] +
                        [(e2, base + k, sign2 * n[k]) for k in range(3)])

    fix(11, range(6))                                   # C1 clamp
    fix(21, range(6))                                   # C2 clamp
    fix(15, range(3)); vec_rows(15, 15, 3, [Y, Z], 0.0)  # bearing about x
    fix(25, range(3)); vec_rows(25, 25, 3, [X, Z], 0.0)  # bearing about y
    for i in (1, 2, 3, 4):
        link_bottom, anode = 10 * i + 101, bnode[i]
        normals = [Y, Z] if i in (1, 3) else [X, Z]      # R joint axis x (B1, B3), y (B2, B4)
        vec_rows(link_bottom, anode, 0, [X, Y, Z])
        vec_rows(link_bottom, anode, 3, normals)
        # S joint: u_top - u_P - theta x (A_i - P) = 0, theta x r = -r x theta
        top, plate = 10 * i + 103, ("plate1" if i in (1, 3) else "plate2")
        r = m.nodes[top] - P
        skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        for a in range(3):
            row = [(top, a, 1.0), (plate, a, -1.0)]
            # theta x r = -skew(r) theta
            row += [(plate, 3 + b, skew[a, b]) for b in range(3)]
            rows.append(row)
    vec_rows("plate2", "plate1", 0, [X, Y, Z])          # articulated R joint at P about w = z
    vec_rows("plate2", "plate1", 3, [X, Y])
    m.rows = rows
    return m


def refine(m, n):
    """Split every segment into n elements (interior nodes free)."""
    if n <= 1:
        return m.segments
    out = []
    for (n1, n2, wd, w, h, g) in m.segments:
        p1, p2 = m.nodes[n1], m.nodes[n2]
        prev = n1
        for k in range(1, n + 1):
            if k == n:
                nxt = n2
            else:
                nxt = ("mid", n1, n2, k)
                m.node(nxt, p1 + (p2 - p1) * k / n)
            out.append((prev, nxt, wd, w, h, g))
            prev = nxt
    return out


def assemble(m, segments, theory, kappa):
    index = {e: 6 * i for i, e in enumerate(m.order)}
    n = 6 * len(m.order)
    K = np.zeros((n, n))
    M = np.zeros((n, n))
    masses = {"A": 0.0, "B": 0.0, "links": 0.0}
    for (n1, n2, wd, w, h, g) in segments:
        ke, me, mass = element_global(m.nodes[n1], m.nodes[n2], wd, w, h, theory, kappa)
        dofs = list(range(index[n1], index[n1] + 6)) + list(range(index[n2], index[n2] + 6))
        K[np.ix_(dofs, dofs)] += ke
        M[np.ix_(dofs, dofs)] += me
        masses[g] += mass
    for name, (mass, inertia) in m.bodies.items():
        i = index[name]
        M[i:i + 3, i:i + 3] += mass * np.eye(3)
        M[i + 3:i + 6, i + 3:i + 6] += inertia
    C = np.zeros((len(m.rows), n))
    for r, row in enumerate(m.rows):
        for e, k, v in row:
            C[r, index[e] + k] += v
    masses["total"] = masses["A"] + masses["B"] + masses["links"] + sum(
        b[0] for b in m.bodies.values())
    return K, M, C, masses, index


def frequencies_nullspace(K, M, C, count):
    Z = sla.null_space(C)
    Kr = Z.T @ K @ Z
    Mr = Z.T @ M @ Z
    Kr = 0.5 * (Kr + Kr.T)
    Mr = 0.5 * (Mr + Mr.T)
    # K_r is positive definite (the joints hold every rigid motion). Factor it, not M_r, and
    # take the largest mu = 1 / lambda of M_r x = mu K_r x: M_r's rotational entries scale
    # with L^3 and its Cholesky factor is ill-conditioned on refined meshes.
    n = Kr.shape[0]
    mu, vec = sla.eigh(Mr, Kr, subset_by_index=[n - count, n - 1])
    lam, vec = 1.0 / mu[::-1], vec[:, ::-1]
    return np.sqrt(lam) / (2 * np.pi), Z.shape[1], Z @ vec


def frequencies_penalty(K, M, C, count, k_pen, length=0.1):
    """Penalty springs k C' C on the unreduced system, in coordinates q = D u whose rotations
    are scaled by a length (q = L theta), so that every row of C D^-1 is a length and k a
    stiffness in N/m: K_q = D^-1 K D^-1 + k (C D^-1)' (C D^-1), M_q = D^-1 M D^-1."""
    n = K.shape[0]
    D = np.ones(n)
    D[np.arange(n) % 6 >= 3] = length
    Cs = C / D
    Ks = (K / D).T / D + k_pen * Cs.T @ Cs
    Ks = 0.5 * (Ks + Ks.T)
    Ms = (M / D).T / D
    Ms = 0.5 * (Ms + Ms.T)
    n = Ks.shape[0]
    mu = sla.eigh(Ms, Ks, eigvals_only=True, subset_by_index=[n - count, n - 1])
    return np.sqrt(1.0 / mu[::-1]) / (2 * np.pi)


def statics(K, M, C, index, offset, g=9.80665):
    """Static response at the home pose (tool axis w = z): the 3 x 3 translational compliance
    [m/N] of the tool point T = P + offset w, and T's displacement [m] under self-weight.

    A force F at T acts on sub-plate I as F at P plus the moment r x F (r = offset w); T moves
    by u_P + theta x r. Self-weight is the consistent load M a of a uniform acceleration
    a = -g e_z of every entity (exact for consistent element masses). Solved on the null
    space of the joint constraints, as the modes are."""
    Z = sla.null_space(C)
    Kr = Z.T @ K @ Z
    Kr = 0.5 * (Kr + Kr.T)
    i = index["plate1"]
    r = np.array([0.0, 0.0, offset])
    skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    # J maps the full DOF to T's displacement: u_T = u_P - skew(r) theta
    J = np.zeros((3, K.shape[0]))
    J[:, i:i + 3] = np.eye(3)
    J[:, i + 3:i + 6] = -skew
    Jr = J @ Z
    fac = sla.cho_factor(Kr)
    Y = sla.cho_solve(fac, Jr.T)
    Ct = Jr @ Y
    a = np.zeros(K.shape[0])
    a[2::6] = -g
    q = sla.cho_solve(fac, Z.T @ (M @ a))
    sag = Jr @ q
    return 0.5 * (Ct + Ct.T), sag


def describe(vec, index):
    """The platform coordinate that moves most in a mode: translations of P (scaled by
    0.1 m), rotations of sub-plate I about x, y, z, and sub-plate II's rotation about z."""
    i, j = index["plate1"], index["plate2"]
    names = ["P along x", "P along y", "P along z", "plate I about x", "plate I about y",
             "plate I about z", "plate II about z"]
    amp = np.concatenate([np.abs(vec[i:i + 3]) / 0.1, np.abs(vec[i + 3:i + 6]), [abs(vec[j + 5])]])
    k = int(np.argmax(amp))
    return f"{names[k]} (share {amp[k] ** 2 / np.sum(amp ** 2):.2f} of the platform motion)"


def self_test():
    """Element-level checks of this script's own beam element, against closed forms."""
    ok = True
    w, h = 0.02, 0.05
    A, Iy, Iz, J = section(w, h)
    # Euler-Bernoulli limit: the Hermite consistent mass rho A L / 420 [156, 22L, 54, -13L, ...].
    L = 0.3
    m = mass_local(L, A, Iy, Iz, np.inf, False)
    a = RHO * A * L / 420
    herm = a * np.array([156, 22 * L, 54, -13 * L, 4 * L * L, -3 * L * L])
    got = np.array([m[1, 1], m[1, 5], m[1, 7], m[1, 11], m[5, 5], m[5, 11]])
    e1 = np.max(np.abs(got / herm - 1))
    print(f"  EB limit of the mass = Hermite cubic consistent mass: max rel. diff {e1:.1e}")
    ok &= e1 < 1e-12
    # Free element: six rigid-body modes.
    k = stiffness_local(L, A, Iy, Iz, J, 5 / 6 * G * A)
    D = np.diag([1, 1, 1, L, L, L] * 2)
    ev = np.linalg.eigvalsh(D @ k @ D)
    print(f"  free element: |lambda_1..6| / lambda_12 = {np.max(np.abs(ev[:6])) / ev[-1]:.1e}, "
          f"lambda_7 / lambda_12 = {ev[6] / ev[-1]:.1e}")
    ok &= np.max(np.abs(ev[:6])) < 1e-11 * ev[-1] and ev[6] > 1e-9 * ev[-1]
    # Simply supported Timoshenko beam, L/h = 3, x-z plane: closed form of Han, Benaroya & Wei
    # (1999): g j X^2 - (1 + (g + j) lambda^2) X + lambda^4 = 0, X = rho A omega^2 L^4 / (E I).
    Lt, n = 3 * h, 200
    kga = 5 / 6 * G * A
    nd = 6 * (n + 1)
    K = np.zeros((nd, nd))
    M = np.zeros((nd, nd))
    ke = stiffness_local(Lt / n, A, Iy, Iz, J, kga)
    me = mass_local(Lt / n, A, Iy, Iz, kga, True)
    for e in range(n):
        K[6 * e:6 * e + 12, 6 * e:6 * e + 12] += ke
        M[6 * e:6 * e + 12, 6 * e:6 * e + 12] += me
    keep = [6 * i + 2 for i in range(1, n)] + [6 * i + 4 for i in range(n + 1)]  # w inside, r_y
    lam = sla.eigh(M[np.ix_(keep, keep)], K[np.ix_(keep, keep)], eigvals_only=True)[::-1][:3]
    f = np.sqrt(1 / lam) / (2 * np.pi)
    g, j = E * Iy / (kga * Lt**2), Iy / (A * Lt**2)
    ref = []
    for nn in range(0, 10):
        l2 = (nn * np.pi) ** 2
        b, c = 1 + (g + j) * l2, 4 * g * j * l2 * l2
        d = np.sqrt(b * b - c)
        ref += ([2 * l2 * l2 / (b + d)] if nn else []) + [(b + d) / (2 * g * j)]
    ref = np.sqrt(np.sort(ref)[:3] * E * Iy / (RHO * A * Lt**4)) / (2 * np.pi)
    e3 = np.max(np.abs(f / ref - 1))
    print(f"  simply supported Timoshenko beam, L/h = 3, 200 elements: "
          + " ".join(f"{x:.2f}" for x in f) + " Hz vs closed form "
          + " ".join(f"{x:.2f}" for x in ref) + f" Hz, max rel. error {e3:.1e}")
    ok &= e3 < 1e-4
    print("self-test " + ("PASS" if ok else "FAIL"))
    return 0 if ok else 1


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="design overrides: " + " ".join(DEFAULTS))
    ap.add_argument("overrides", nargs="*", metavar="key=value",
                    help="design values, e.g. r1=0.065 link.h=0.03 (defaults: Table 1)")
    ap.add_argument("--theory", choices=["euler-bernoulli", "timoshenko"], default="euler-bernoulli")
    ap.add_argument("--kappa", type=float, default=5.0 / 6.0, help="shear coefficient (5/6)")
    ap.add_argument("--mesh", type=int, default=1, help="elements per segment (1 = 121 DOF)")
    ap.add_argument("--modes", type=int, default=6)
    ap.add_argument("--joints", choices=["nullspace", "penalty"], default="nullspace")
    ap.add_argument("--penalty", type=float, nargs="+", default=[1e10, 1e12, 1e14, 1e16],
                    help="penalty stiffnesses [N/m] for --joints penalty")
    ap.add_argument("--stiffness", action="store_true",
                    help="print the static compliance and stiffness at the tool point and the "
                         "tool point's sag under self-weight (home pose, tool axis z)")
    ap.add_argument("--offset", type=float, default=0.0,
                    help="tool point T = P + offset * w [m] for --stiffness (0: at P)")
    ap.add_argument("--check", action="store_true",
                    help="compare with MODEL.md's Euler-Bernoulli reference (mesh 1, Table 1); "
                         "exit 1 beyond 0.05 %%")
    ap.add_argument("--self-test", action="store_true",
                    help="check this script's beam element against closed forms and exit")
    args = ap.parse_args(argv)
    if args.self_test:
        return self_test()
    if args.mesh < 1 or args.modes < 1 or not args.kappa > 0:
        ap.error("--mesh and --modes must be >= 1, --kappa > 0")
    design = dict(DEFAULTS)
    for o in args.overrides:
        key, _, val = o.partition("=")
        if key not in design or not val:
            ap.error(f"unknown design value '{o}' (keys: {' '.join(DEFAULTS)})")
        design[key] = float(val)
    m = build(design)
    segs = refine(m, args.mesh)
    K, M, C, masses, index = assemble(m, segs, args.theory, args.kappa)
    print(f"theory {args.theory}" + (f" (kappa {args.kappa:.6g})" if args.theory == "timoshenko" else "")
          + f", mesh {args.mesh}, joints {args.joints}")
    print("masses [kg]: " + ", ".join(f"{k} {v:.4f}" for k, v in masses.items()))
    if args.stiffness:
        Ct, sag = statics(K, M, C, index, args.offset)
        print(f"tool point T = P + {args.offset:g} w, w = z (home pose)")
        print("compliance C_T [m/N], global x, y, z:")
        for row in Ct:
            print("  " + " ".join(f"{v: .12e}" for v in row))
        kd = 1.0 / np.diag(Ct) / 1e6
        lat = 1.0 / np.max(np.linalg.eigvalsh(Ct[:2, :2])) / 1e6
        print(f"stiffness [N/um]: x {kd[0]:.6f}, y {kd[1]:.6f}, z {kd[2]:.6f}, "
              f"axial (z) {kd[2]:.6f}, least lateral {lat:.6f}")
        print("displacement under self-weight (g = 9.80665 along -z) [um]: " + " ".join(f"{1e6 * v:.9f}" for v in sag))
    if args.joints == "nullspace":
        f, ndof, vecs = frequencies_nullspace(K, M, C, args.modes)
        print(f"generalized coordinates: {ndof} (full {K.shape[0]}, constraints {np.linalg.matrix_rank(C)})")
        for i, fi in enumerate(f):
            print(f"  mode {i + 1}: {fi:10.4f} Hz   {describe(vecs[:, i], index)}")
    else:
        exact, _, _ = frequencies_nullspace(K, M, C, args.modes)
        prev = None
        for kp in args.penalty:
            f = frequencies_penalty(K, M, C, args.modes, kp)
            moved = "" if prev is None else f"  change {np.max(np.abs(f / prev - 1)):.1e}"
            off = np.max(np.abs(f / exact - 1))
            print(f"  k = {kp:.0e} N/m: " + " ".join(f"{x:9.4f}" for x in f)
                  + f"  vs null space {off:.1e}" + moved)
            prev = f
        print("  null space:      " + " ".join(f"{x:9.4f}" for x in exact))
    if args.check:
        if args.mesh != 1 or args.theory != "euler-bernoulli" or args.joints != "nullspace" or design != DEFAULTS:
            ap.error("--check needs the defaults (Table 1, euler-bernoulli, mesh 1, nullspace)")
        err = np.abs(f / np.array(REFERENCE_HZ) - 1)
        merr = max(abs(masses[k] / v - 1) for k, v in REFERENCE_MASS.items())
        print("MODEL.md reference: " + " ".join(f"{x:.2f}" for x in REFERENCE_HZ))
        print(f"max frequency error {100 * err.max():.4f} %, max mass error {100 * merr:.4f} %, "
              f"DOF {ndof} (reference {REFERENCE_DOF})")
        ok = err.max() < 5e-4 and merr < 5e-4 and ndof == REFERENCE_DOF
        print("PASS" if ok else "FAIL")
        return 0 if ok else 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
