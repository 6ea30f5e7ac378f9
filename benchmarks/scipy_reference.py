"""A plain numpy + SciPy ``solve_ivp`` implementation of flexarm's E3-type closed loop.

The run (issue 11): the non-adaptive controller (Kp = 800, Kd = 60, ka = 1, SPEC 3.1)
on the 5-DOF ``paper`` model, quintic reference to (π/2, −π/2) over 1.5 s, payload
0.2 → 1.2 → 0.5 kg at 1 s and 2 s, viscous + Coulomb joint friction (compensated by the
controller's nominal model), 4 s, RK45 at rtol 1e-8 / atol 1e-10 — what a control
engineer would write with numpy and SciPy in an afternoon, written straight from
SPEC 1.2–1.4 and 2:

* the mass matrix M(q) = Σ m JᵀJ over 4 Gauss points per element and the velocity
  product h(q, q̇) = Σ m Jᵀ(J̇q̇), vectorised over the points with numpy;
* the controller's own model is the same model at the nominal payload;
* the exact 2 × 2 algebraic loop for the measured θ̈ (SPEC 3.1).

The constant reduction bases T_k come from ``flexarm.ArmModel.basis`` (they are
constant matrices; the nonlinear dynamics are evaluated here). Before timing, the
script checks that this implementation *is* flexarm's model: M(q), h(q, q̇) and K agree
with ``ArmModel.mass_matrix``/``bias``/``stiffness`` at random states.

Used by ``benchmarks/closed_loop_speed.py``; run on its own it prints the check and
one timed run.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

import flexarm as fa

GAUSS_X, GAUSS_W = np.polynomial.legendre.leggauss(4)


def hermite(s: np.ndarray, le: float) -> np.ndarray:
    """Cubic Hermite shape functions (u_a, v_a, u_b, v_b) at s ∈ [0, 1] of an element of length le."""
    return np.stack([1 - 3 * s**2 + 2 * s**3, le * (s - 2 * s**2 + s**3),
                     3 * s**2 - 2 * s**3, le * (-s**2 + s**3)], axis=-1)


class NumpyArm:
    """The two-link arm of SPEC 1.3–1.4 in a reduced basis, evaluated with numpy."""

    def __init__(self, model: fa.ArmModel):
        p = model.params
        if any((p.payload_inertia, p.joint2_mass, p.joint2_stator_inertia, p.joint2_rotor_inertia,
                p.geometric_stiffening, p.modal_damping, *p.rayleigh_damping)):
            raise ValueError("the reference implements the Table I arm only (no joint-2 mass, "
                             "rotary payload inertia, stiffening or damping)")
        self.p = p
        self.n = model.ndof
        self.L = p.link_lengths
        T = [model.basis(1), model.basis(2)]
        self.m = [T[0].shape[1], T[1].shape[1]]
        self.off = [2, 2 + self.m[0]]
        ei, rho_a = p.ei, p.rho_a
        self.phi, self.x, self.wgt, self.K = [], [], [], np.zeros((self.n, self.n))
        for k in range(2):
            ne, le = p.elements[k], self.L[k] / p.elements[k]
            s = (GAUSS_X + 1) / 2
            N = hermite(s, le)                                  # (4, 4)
            ndof = 2 * ne
            rows = np.zeros((ne * 4, ndof + 2))                 # with the clamped node 0
            for e in range(ne):
                rows[4 * e:4 * e + 4, 2 * e:2 * e + 4] = N
            self.phi.append(rows[:, 2:] @ T[k])                 # w_k(x_g) = φ_k(x_g) ξ_k
            self.x.append(np.concatenate([(e + s) * le for e in range(ne)]))
            self.wgt.append(np.tile(GAUSS_W * le / 2 * rho_a, ne))
            Ke = ei / le**3 * np.array([[12, 6 * le, -12, 6 * le], [6 * le, 4 * le**2, -6 * le, 2 * le**2],
                                        [-12, -6 * le, 12, -6 * le], [6 * le, 2 * le**2, -6 * le, 4 * le**2]])
            Kfull = np.zeros((ndof + 2, ndof + 2))
            for e in range(ne):
                Kfull[2 * e:2 * e + 4, 2 * e:2 * e + 4] += Ke
            o = self.off[k]
            self.K[o:o + self.m[k], o:o + self.m[k]] = T[k].T @ Kfull[2:, 2:] @ T[k]
        # End of link 1 (u_e, v_e) and tip of link 2 in terms of the reduced coordinates.
        self.end1 = T[0][-2:, :]                                # rows u_e, v_e
        self.tip2 = T[1][-2, :]                                 # w_2(L2)

    def _link2_points(self, payload: float):
        """Link-2 Gauss points plus the payload as one more point mass at x = L2."""
        x = np.append(self.x[1], self.L[1])
        phi = np.vstack([self.phi[1], self.tip2])
        wgt = np.append(self.wgt[1], payload)
        return x, phi, wgt

    def mass_and_bias(self, q: np.ndarray, qd: np.ndarray, payload: float):
        """M(q) and h(q, q̇) of SPEC 1.4 (hub I0 + distributed link mass + payload point)."""
        n, (m1, m2), (o1, o2) = self.n, self.m, self.off
        th1d, th2d = qd[0], qd[1]
        xi1, xi1d = q[o1:o1 + m1], qd[o1:o1 + m1]
        xi2, xi2d = q[o2:o2 + m2], qd[o2:o2 + m2]
        M = np.zeros((n, n))
        h = np.zeros(n)
        M[0, 0] = self.p.hub_inertia
        # Link 1, body frame of θ1: b = [x, w1]; J_b = [S b | 0 | [0, φ1] | 0].
        x, phi, wgt = self.x[0], self.phi[0], self.wgt[0]
        w, wd = phi @ xi1, phi @ xi1d
        J = np.zeros((x.size, 2, n))
        J[:, 0, 0], J[:, 1, 0] = -w, x
        J[:, 1, o1:o1 + m1] = phi
        a = np.stack([-x * th1d**2 - 2 * th1d * wd, -w * th1d**2], axis=1)
        M += np.einsum("p,pin,pim->nm", wgt, J, J)
        h += np.einsum("p,pin,pi->n", wgt, J, a)
        # Link 2 (and payload), frame α = θ1 + v_e + θ2; β = v_e + θ2 turns frame θ1 into α.
        ue, ve = self.end1 @ xi1
        ued, ved = self.end1 @ xi1d
        beta = ve + q[1]
        ad = th1d + ved + th2d
        cb, sb = np.cos(beta), np.sin(beta)
        RbT = np.array([[cb, sb], [-sb, cb]])
        e = np.array([self.L[0], ue])
        Se = np.array([-e[1], e[0]])
        x, phi, wgt = self._link2_points(payload)
        w, wd = phi @ xi2, phi @ xi2d
        Sc = np.stack([-w, x], axis=1)                          # S c, c = [x, w2]
        J = np.zeros((x.size, 2, n))
        J[:, :, 0] = (RbT @ Se)[None, :] + Sc
        J[:, :, 1] = Sc
        J[:, :, o1:o1 + m1] = (RbT[:, 1:2] @ self.end1[0:1, :])[None] + Sc[:, :, None] * self.end1[1][None, None, :]
        J[:, 1, o2:o2 + m2] = phi
        a_e = RbT @ (-e * th1d**2 + 2 * th1d * np.array([-ued, 0.0]))
        a = a_e[None, :] + np.stack([-x * ad**2 - 2 * ad * wd, -w * ad**2], axis=1)
        M += np.einsum("p,pin,pim->nm", wgt, J, J)
        h += np.einsum("p,pin,pi->n", wgt, J, a)
        return M, h

    def friction(self, thd: np.ndarray) -> np.ndarray:
        p = self.p
        return p.viscous_friction * thd + p.coulomb_friction * (2 / np.pi) * np.arctan(thd / p.friction_epsilon)


def quintic(t: float, start, target, duration: float):
    """Minimum-jerk θ_r, θ̇_r, θ̈_r (SPEC 3.1)."""
    s = min(max(t / duration, 0.0), 1.0)
    d = np.asarray(target) - np.asarray(start)
    pos = np.asarray(start) + d * (10 * s**3 - 15 * s**4 + 6 * s**5)
    vel = d * (30 * s**2 - 60 * s**3 + 30 * s**4) / duration if t < duration else 0 * d
    acc = d * (60 * s - 180 * s**2 + 120 * s**3) / duration**2 if t < duration else 0 * d
    return pos, vel, acc


class E3Loop:
    """Plant (payload from the schedule) + non-adaptive law + feedback linearisation on the nominal model."""

    def __init__(self, plant: NumpyArm, ctrl: NumpyArm, kp=800.0, kd=60.0, ka=1.0,
                 target=(np.pi / 2, -np.pi / 2), duration=1.5, nominal_payload=0.2):
        self.plant, self.ctrl = plant, ctrl
        self.kp, self.kd, self.ka = kp, kd, ka
        self.target, self.duration = target, duration
        self.nominal = nominal_payload
        self.payload = nominal_payload
        self.B = np.zeros((plant.n, 2))
        self.B[0, 0] = self.B[1, 1] = 1.0

    def rhs(self, t, x):
        n = self.plant.n
        q, qd = x[:n], x[n:]
        r, rd, rdd = quintic(t, (0.0, 0.0), self.target, self.duration)
        nu0 = rdd * (1 + self.ka) - self.kp * (q[:2] - r) - self.kd * (qd[:2] - rd)
        # Inner loop (SPEC 2) on the controller's model: τ = D̂⁻¹(ν − â) + f̂, ν = ν0 − ka θ̈.
        Mc, hc = self.ctrl.mass_and_bias(q, qd, self.nominal)
        acc_c = np.linalg.solve(Mc, np.column_stack([-hc - self.ctrl.K @ q, self.B]))
        a_r, D_r = acc_c[:2, 0], acc_c[:2, 1:]
        Dinv = np.linalg.inv(D_r)
        tau0 = Dinv @ (nu0 - a_r) + self.ctrl.friction(qd[:2])
        A = -self.ka * Dinv
        # Plant: q̈ = M⁻¹(B(τ − f) − h − Kq), τ = τ0 + Aθ̈ → (I − Y_r A) θ̈ = x0_r.
        M, h = self.plant.mass_and_bias(q, qd, self.payload)
        sol = np.linalg.solve(M, np.column_stack([self.B @ (tau0 - self.plant.friction(qd[:2])) - h - self.plant.K @ q,
                                                  self.B]))
        x0, Y = sol[:, 0], sol[:, 1:]
        thdd = np.linalg.solve(np.eye(2) - Y[:2] @ A, x0[:2])
        return np.concatenate([qd, x0 + Y @ (A @ thdd)])


def run(t_end=4.0, rtol=1e-8, atol=1e-10, dt_out=1e-3, switches=((1.0, 1.2), (2.0, 0.5))):
    """The E3 run with RK45, stopping at the payload switches; returns (t, x, nfev)."""
    model = fa.ArmModel(fa.ArmParams(coulomb_friction=0.07), "paper")
    arm = NumpyArm(model)
    loop = E3Loop(arm, arm)
    x = np.zeros(2 * arm.n)
    edges = [0.0] + [s[0] for s in switches] + [t_end]
    masses = [0.2] + [s[1] for s in switches]
    ts, xs, nfev = [], [], 0
    for (a, b), mass in zip(zip(edges[:-1], edges[1:]), masses):
        loop.payload = mass
        grid = np.arange(round(a / dt_out), round(b / dt_out) + 1) * dt_out
        sol = solve_ivp(loop.rhs, (a, b), x, method="RK45", rtol=rtol, atol=atol, t_eval=grid)
        if sol.status != 0:
            raise RuntimeError(sol.message)
        ts.append(sol.t if not ts else sol.t[1:])
        xs.append(sol.y.T if not xs else sol.y.T[1:])
        x, nfev = sol.y[:, -1], nfev + sol.nfev
    return np.concatenate(ts), np.vstack(xs), nfev


def check_against_flexarm(seed=0, trials=5) -> float:
    """Largest relative difference of M, h, K between this implementation and flexarm's."""
    rng = np.random.default_rng(seed)
    model = fa.ArmModel(fa.ArmParams(coulomb_friction=0.07), "paper")
    arm = NumpyArm(model)
    worst = np.max(np.abs(arm.K - model.stiffness())) / np.max(np.abs(model.stiffness()))
    for _ in range(trials):
        q = rng.normal(size=arm.n) * np.r_[1.0, 1.0, 0.01 * np.ones(arm.n - 2)]
        qd = rng.normal(size=arm.n) * np.r_[3.0, 3.0, 0.5 * np.ones(arm.n - 2)]
        M, h = arm.mass_and_bias(q, qd, model.params.payload_mass)
        Mf, hf = model.mass_matrix(q), model.bias(q, qd)
        worst = max(worst, np.max(np.abs(M - Mf)) / np.max(np.abs(Mf)), np.max(np.abs(h - hf)) / np.max(np.abs(hf)))
    return float(worst)


if __name__ == "__main__":
    print(f"max relative difference of M, h, K against flexarm: {check_against_flexarm():.2e}")
    t0 = time.perf_counter()
    t, x, nfev = run()
    print(f"numpy + solve_ivp E3 run: {time.perf_counter() - t0:.2f} s, {nfev} RHS evaluations, "
          f"theta(4 s) = {x[-1, :2]}")
