"""Independent references for the reach benchmarks: the exact support function of the reach set
by quadrature, Monte Carlo trajectories simulated exactly, and the checks that use them.

Everything is in the deviation coordinates of `export.AircraftProblem`:

    x' = A x + B u,   x(0) in E(x0, X0),   u(s) in E(p, P)

    rho(l | R(t)) = l'c(t) + sqrt(l' Phi(t) X0 Phi(t)' l) + int_0^t |P^{1/2} B' e^{A' r} l| dr,
    c(t) = Phi(t) x0 + int_0^t e^{A r} dr B p,   Phi(t) = e^{A t}.

The integral is computed by composite Gauss-Legendre quadrature (`nodes` points on each of
`pieces` pieces of every sample interval), its error estimated by repeating it with twice the
pieces. Nothing here uses the engine's numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from export import AircraftProblem


def psd_sqrt(M: np.ndarray) -> np.ndarray:
    w, U = np.linalg.eigh(0.5 * (M + M.T))
    return (U * np.sqrt(np.clip(w, 0.0, None))) @ U.T


def discretise(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation: (e^{A h}, int_0^h e^{A s} ds B)."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = scipy.linalg.expm(M * h)
    return E[:n, :n], E[:n, n:]


def exact_centers(prob: AircraftProblem) -> np.ndarray:
    """c(t_k) for every sample, (K, n), stepping the exact discretisation."""
    h = prob.horizon / prob.samples
    Phi, Gam = discretise(prob.a, prob.b, h)
    c = np.empty((prob.times.size, prob.n))
    c[0] = prob.x0
    for k in range(1, prob.times.size):
        c[k] = Phi @ c[k - 1] + Gam @ prob.p
    return c


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


class Quadrature:
    """Nodes r_j over [0, T] grouped by sample interval, with M_j = P^{1/2} B' e^{A' r_j}."""

    def __init__(self, prob: AircraftProblem, nodes: int = 8, pieces: int = 2):
        self.prob = prob
        K = prob.times.size
        I = K - 1
        h = prob.horizon / prob.samples
        x, w = np.polynomial.legendre.leggauss(nodes)
        edges = np.linspace(0.0, h, pieces + 1)
        offs, wts = [], []
        for a, b in zip(edges[:-1], edges[1:]):
            offs.append(0.5 * (b - a) * x + 0.5 * (a + b))
            wts.append(0.5 * (b - a) * w)
        offs = np.concatenate(offs)  # (q,) offsets inside one sample interval
        self.weights = np.concatenate(wts)  # (q,)
        q = offs.size
        Eoff = np.array([scipy.linalg.expm(prob.a * o) for o in offs])  # (q, n, n)
        Ph = scipy.linalg.expm(prob.a * h)
        Ps = psd_sqrt(prob.P)
        PsBt = Ps @ prob.b.T  # (m, n)
        # M[i, j] = P^{1/2} B' (Phi(t_i) e^{A off_j})'  for interval i, node j.
        M = np.empty((I, q, prob.m, prob.n))
        Phi_i = np.eye(prob.n)
        for i in range(I):
            E = Phi_i @ Eoff  # (q, n, n): e^{A (t_i + off_j)}
            M[i] = PsBt @ E.transpose(0, 2, 1)
            Phi_i = Phi_i @ Ph
        self.M = M
        self.I, self.q = I, q

    def along_curves(self, L: np.ndarray) -> np.ndarray:
        """int_0^{t_k} |P^{1/2} B' e^{A' r} l_k| dr for curves L (D, K, n): (D, K)."""
        D, K, _ = L.shape
        mask = (np.arange(self.I)[:, None] < np.arange(K)[None, :]).astype(float)  # (I, K)
        out = np.empty((D, K))
        for d in range(D):
            # (I, q, m, K): M[i, j] @ l_k for every k
            V = np.einsum("ijmn,kn->ijkm", self.M, L[d], optimize=True)
            V = np.linalg.norm(V, axis=-1)  # (I, q, K)
            S = np.einsum("j,ijk->ik", self.weights, V)  # (I, K)
            out[d] = np.sum(S * mask, axis=0)
        return out

    def fixed(self, V: np.ndarray) -> np.ndarray:
        """The same integral for fixed directions V (M, n) at every sample: (K, M)."""
        W = np.linalg.norm(np.einsum("ijmn,vn->ijvm", self.M, V, optimize=True), axis=-1)
        S = np.einsum("j,ijv->iv", self.weights, W)  # (I, M)
        return np.vstack([np.zeros((1, V.shape[0])), np.cumsum(S, axis=0)])


@dataclass
class ExactSupport:
    centers: np.ndarray  # (K, n) exact centres
    curves: np.ndarray  # (D, K, n) unit good-curve directions used
    rho: np.ndarray  # (D, K) exact support along the curves
    half: np.ndarray  # (D, K) rho - l'c (half-width)
    err: float  # max |difference| between the two quadrature resolutions (absolute)
    quad: Quadrature


def exact_support(prob: AircraftProblem, curves: np.ndarray, nodes: int = 8) -> ExactSupport:
    """Exact support along unit curves (D, K, n), with an error estimate."""
    c = exact_centers(prob)
    Phi_k = np.array([scipy.linalg.expm(prob.a * t) for t in prob.times])  # (K, n, n)
    q1 = Quadrature(prob, nodes=nodes, pieces=1)
    q2 = Quadrature(prob, nodes=nodes, pieces=2)
    i1 = q1.along_curves(curves)
    i2 = q2.along_curves(curves)
    # sqrt(l' Phi X0 Phi' l) = |X0^{1/2} Phi' l|
    X0s = psd_sqrt(prob.X0)
    y = np.einsum("ab,kcb,dkc->dka", X0s, Phi_k, curves, optimize=True)
    init = np.linalg.norm(y, axis=-1)
    half = init + i2
    rho = np.einsum("dkn,kn->dk", curves, c) + half
    return ExactSupport(c, curves, rho, half, float(np.max(np.abs(i1 - i2))), q2)


def exact_support_fixed(prob: AircraftProblem, ex: ExactSupport, V: np.ndarray) -> np.ndarray:
    """Exact support along fixed unit directions V (M, n) at every sample: (K, M)."""
    Phi_k = np.array([scipy.linalg.expm(prob.a * t) for t in prob.times])
    X0s = psd_sqrt(prob.X0)
    init = np.linalg.norm(np.einsum("ab,kcb,vc->kva", X0s, Phi_k, V, optimize=True), axis=-1)
    return ex.centers @ V.T + init + ex.quad.fixed(V)


def support_of(centers: np.ndarray, shapes: np.ndarray, L: np.ndarray) -> np.ndarray:
    """rho(l_dk | E(c_k, Q_dk)) for curves L (D, K, n): (D, K)."""
    quad = np.einsum("dki,dkij,dkj->dk", L, shapes, L, optimize=True)
    return np.einsum("dkn,kn->dk", L, centers) + np.sqrt(np.clip(quad, 0.0, None))


def support_fixed(centers: np.ndarray, shapes: np.ndarray, V: np.ndarray) -> np.ndarray:
    """rho(v | E(c_k, Q_dk)) for directions V (M, n): (D, K, M)."""
    quad = np.einsum("vi,dkij,vj->dkv", V, shapes, V, optimize=True)
    return (centers @ V.T)[None, :, :] + np.sqrt(np.clip(quad, 0.0, None))


# ------------------------------------------------------------------------------------------
# Monte Carlo trajectories
# ------------------------------------------------------------------------------------------


@dataclass
class Trajectories:
    x: np.ndarray  # (T, K, n) states at the samples
    kinds: list[str]  # per trajectory


def _ball(rng: np.random.Generator, count: int, dim: int, boundary: bool) -> np.ndarray:
    z = rng.standard_normal((count, dim))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    if not boundary:
        z *= rng.uniform(size=(count, 1)) ** (1.0 / dim)
    return z


def simulate(
    prob: AircraftProblem, n_random: int = 2000, seed: int = 7, extremal_substeps: int = 8
) -> Trajectories:
    """Trajectories at the sample times, simulated exactly (zero-order hold, scipy expm).

    Random ones (n_random, seed): initial points in E(x0, X0), half on its boundary; controls
    in E(p, P), piecewise constant on the sample grid, in three equal groups: a new boundary
    point every sample, one boundary point held all the way, and interior points every sample.
    Extremal ones, two per direction (+-l0): the initial point and the control that maximise
    +-l(t)' x(t) along the good curve at every sample at once (u(s) = p +- P B' l(s) / |P^{1/2}
    B' l(s)|, held constant on `extremal_substeps` pieces of every sample interval, its value
    taken at each piece's midpoint), so they come within O(step^2) of the reach set's boundary
    along every l(t_k).
    """
    rng = np.random.default_rng(seed)
    n, m = prob.n, prob.m
    K = prob.times.size
    h = prob.horizon / prob.samples
    Phi, Gam = discretise(prob.a, prob.b, h)
    X0s, Ps = psd_sqrt(prob.X0), psd_sqrt(prob.P)
    xs, kinds = [], []

    if n_random > 0:
        z0 = np.vstack(
            [_ball(rng, n_random - n_random // 2, n, True), _ball(rng, n_random // 2, n, False)]
        )
        x = prob.x0[None, :] + z0 @ X0s.T  # (R, n)
        g = np.arange(n_random) % 3
        held = _ball(rng, n_random, m, True)
        out = np.empty((n_random, K, n))
        out[:, 0] = x
        for k in range(1, K):
            w = np.where(
                (g == 0)[:, None],
                _ball(rng, n_random, m, True),
                np.where((g == 1)[:, None], held, _ball(rng, n_random, m, False)),
            )
            u = prob.p[None, :] + w @ Ps.T
            x = x @ Phi.T + u @ Gam.T
            out[:, k] = x
        xs.append(out)
        kinds += [("switching", "held", "interior")[i] for i in g]

    # Extremal trajectories along the good curves.
    S = extremal_substeps
    hs = h / S
    Phs, Gas = discretise(prob.a, prob.b, hs)
    # l(s) on [t_k, t_k+1]: e^{-A'(s - t_k)} l_k, at the piece midpoints.
    mids = (np.arange(S) + 0.5) * hs
    Emid = np.array([scipy.linalg.expm(-prob.a.T * s) for s in mids])  # (S, n, n)
    L = prob.good_curves  # (D, K, n)
    for d in range(L.shape[0]):
        for sign in (1.0, -1.0):
            l0 = sign * L[d, 0]
            y = X0s @ l0
            x = prob.x0 + X0s @ (y / np.linalg.norm(y))
            out = np.empty((K, n))
            out[0] = x
            for k in range(K - 1):
                lk = sign * L[d, k]
                for s in range(S):
                    ls = Emid[s] @ lk
                    v = Ps @ (prob.b.T @ ls)
                    nv = np.linalg.norm(v)
                    u = prob.p + (Ps @ (v / nv) if nv > 0 else 0.0)
                    x = Phs @ x + Gas @ u
                out[k + 1] = x
            xs.append(out[None])
            kinds.append("extremal")
    return Trajectories(np.concatenate(xs, axis=0), kinds)


@dataclass
class Containment:
    worst: float  # max over trajectories, samples 1.., directions of (x-c)' Q^+ (x-c)
    violations: dict  # threshold label -> count of (trajectory, sample, direction) > 1 + tol
    trajectories_violating: dict  # threshold label -> trajectories with any violation
    checked: int  # (trajectory, sample, direction) triples
    worst_at: dict


THRESHOLDS = {"1e-9": 1e-9, "1e-6": 1e-6, "1e-3": 1e-3}


def containment(traj: Trajectories, centers: np.ndarray, shapes: np.ndarray) -> Containment:
    """Membership of every trajectory point in every ellipsoid E(c_k, Q_dk) of the tube.

    The value (x - c)' Q^{-1} (x - c) is computed by eigen-decomposition (directions of zero
    eigenvalue count as outside when x - c has a component there)."""
    T, K, n = traj.x.shape
    D = shapes.shape[0]
    diff = traj.x - centers[None, :, :]  # (T, K, n)
    worst = -np.inf
    worst_at: dict = {}
    counts = {k: 0 for k in THRESHOLDS}
    bad_traj = {k: np.zeros(T, dtype=bool) for k in THRESHOLDS}
    for d in range(D):
        w, U = np.linalg.eigh(shapes[d])  # (K, n), (K, n, n)
        scale = np.max(np.abs(w), axis=1, keepdims=True)
        tiny = w <= 1e-15 * scale
        winv = np.where(tiny, 0.0, 1.0 / np.where(tiny, 1.0, w))
        y = np.einsum("kni,tkn->tki", U, diff, optimize=True)  # (T, K, n)
        val = np.einsum("tki,ki->tk", y * y, winv)
        off = np.einsum("tki,ki->tk", y * y, tiny.astype(float))
        val = np.where(off > 1e-24, np.inf, val)
        later = val[:, 1:]  # the worst after sample 0 (where boundary points give exactly 1)
        i = np.unravel_index(int(np.argmax(later)), later.shape)
        i = (i[0], i[1] + 1)
        if val[i] > worst:
            worst = float(val[i])
            worst_at = {
                "direction": d,
                "trajectory": int(i[0]),
                "kind": traj.kinds[i[0]],
                "sample": int(i[1]),
            }
        for label, tol in THRESHOLDS.items():
            over = val > 1.0 + tol
            counts[label] += int(np.sum(over))
            bad_traj[label] |= np.any(over, axis=1)
    return Containment(
        worst,
        counts,
        {k: int(np.sum(v)) for k, v in bad_traj.items()},
        T * K * D,
        worst_at,
    )
