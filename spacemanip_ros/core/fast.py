"""
Fast path for every dynamic term of the free-floating system (Model/Data split).

The paper's route (:mod:`~spacemanip_ros.core.dynamics`, :mod:`~spacemanip_ros.core.reduction`)
builds ``bar M`` from stacked body Jacobians and ``bar C dphi`` from the ``dM/dphi`` tensor,
O(n^3)–O(n^4) work in many small numpy calls. :class:`FastModel` computes the same quantities
with the spatial-vector algorithms expressed in the world (spatial) frame, every recursion
written as one prefix sum so each term is a fixed number of batched numpy calls:

* kinematics: the exponentials of eq. (5) for all joints in one batched product, the prefix
  products ``E_1 ... E_i`` of eq. (14) by a log-depth (Hillis–Steele) scan, the spatial
  Jacobian columns ``Ad_{E_1...E_{i-1}} xi_i`` of eqs. (20)–(22);
* ``bar M``: the composite-rigid-body algorithm (Featherstone, *Rigid Body Dynamics
  Algorithms*, 2008, §6.2) in the world frame: ``bar M_ij = J_i^T I^c_j J_j`` for ``i <= j``,
  ``I^c_j`` the world inertia of every body that moves with coordinate j (a suffix sum), plus
  the arm joints' armature on the diagonal (the momentum ``F`` rows carry none);
* ``bar C dphi``: the recursive Newton–Euler algorithm (Featherstone §5.3) in the world frame
  with zero acceleration: velocities and velocity-product accelerations as prefix sums over the
  joints, body wrenches ``I a - ad_V^T I V``, joint forces as suffix sums over the bodies;
* momentum (eq. 65): ``sum_k I_k V_k = sum_i (I^c_i J_i) dphi_i``, no base Jacobian inverse;
* the reduced terms on the level set (eqs. 68, 83–91) from the full ones, with the base
  Jacobian folded out: ``J_0 S = (I^c_0)^-1 F_m`` and ``J_0 B = (I^c_0)^-1 mu``.

Twists are ``[v; w]`` (linear first) and wrenches ``[f; n]``, so the blocks of Featherstone's
``[w; v]`` formulas swap: ``ad_V = [[w~, v~], [0, w~]]`` and the force cross product is
``-ad_V^T``. A world inertia is ``I^s = Ad_{g^-1}^T D Ad_{g^-1}`` (eq. 30 moved to the world
frame). Like Pinocchio's ``Data``, a :class:`FastModel` owns work arrays: use one per thread.

Two backends implement these algorithms: :class:`NumpyData` here (batched prefix/suffix sums,
numpy only) and :class:`~spacemanip_ros.core.fast_numba.NumbaData` (the same recursions as
compiled loops, one call per term, ~7x faster on the paper's robot: see
``benchmarks/bench_dynamics.py``). :class:`FastModel` picks numba where it is installed.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .errors import SingularBaseError
from .kinematics import BASE_SINGULARITY_COS
from .lie import ad, hat3
from .robot import RobotModel
from .terms import ControlTerms, resolve_dynamics


def _hat_basis() -> np.ndarray:
    """Return ``L`` (3, 9) with ``(u @ L).reshape(3, 3) = hat3(u)`` (batched over rows of u)."""
    return np.array([hat3(e).ravel() for e in np.eye(3)])


def _ad_basis() -> np.ndarray:
    """Return ``Gamma`` (6, 36) with ``(V @ Gamma).reshape(6, 6) = ad(V)`` (eq. 10), batched."""
    return np.array([ad(e).ravel() for e in np.eye(6)])


def _exp_basis(xi: np.ndarray) -> np.ndarray:
    """
    Return ``G`` (n, 4, 16) with ``exp(xi_i^ t) = ([1, sin t, cos t, t] @ G_i).reshape(4, 4)``.

    Eqs. (3), (5)–(6) in the form ``R = I + sin t K + (1 - cos t) K^2`` and
    ``p = (t I + (1 - cos t) K + (t - sin t) K^2) v`` with ``K = w~``; it holds for unit ``w``
    (revolute) and for ``w = 0`` (prismatic, ``p = t v``).
    """
    n = len(xi)
    G = np.zeros((n, 4, 4, 4))
    for i, (v, w) in enumerate(zip(xi[:, :3], xi[:, 3:], strict=True)):
        K = hat3(w)
        K2 = K @ K
        G[i, 0] = np.eye(4)
        G[i, 0, :3, :3] += K2  # the 1 of (1 - cos t)
        G[i, 0, :3, 3] = K @ v
        G[i, 1, :3, :3] = K  # sin t
        G[i, 1, :3, 3] = -K2 @ v
        G[i, 2, :3, :3] = -K2  # cos t
        G[i, 2, :3, 3] = -K @ v
        G[i, 3, :3, 3] = v + K2 @ v  # t
    return G.reshape(n, 4, 16)


class NumpyData:
    """
    Constant and work arrays of one :class:`RobotModel` for the numpy backend.

    Every recursion is a prefix or suffix sum over batched 6-vectors and 6x6 matrices, so each
    term costs a fixed number of numpy calls whatever the number of bodies.
    """

    def __init__(self, robot: RobotModel) -> None:
        n, nb = robot.n_dof, robot.n_bodies
        self.n, self.n_bodies, self.n_arm = n, nb, robot.n_arm
        self._G_exp = _exp_basis(robot.xi)
        self._xi_cols = np.ascontiguousarray(
            np.stack([robot.xi[:, :3], robot.xi[:, 3:]], axis=2))  # (n, 3, 2): [v w]
        self._L_hat = _hat_basis()
        gamma = _ad_basis()
        self._G_ad = gamma
        self._G_adT = -np.transpose(gamma.reshape(6, 6, 6), (0, 2, 1)).reshape(6, 36)
        self._body_l = np.asarray(robot.body_l)
        self._c0 = np.array(robot.body_g0[:, :3, 3])
        self._mass = np.array(robot.body_D[:, 0, 0])
        self._I_com = np.array(robot.body_D[:, 3:, 3:])
        # First body moving with coordinate i (bodies are sorted by l_k): I^c_i = suffix sum.
        self._first_body = np.searchsorted(self._body_l, np.arange(n), side="right")
        self._upper = np.triu(np.ones((n, n), dtype=bool))
        # The armature on bar M's diagonal (zeros on the base rows), None without armature.
        self._armature = (np.concatenate([np.zeros(6), robot.joint_armature])
                          if robot.joint_armature.any() else None)
        self._out_l = int(robot.out_l)
        self._out_g0 = np.array(robot.out_g0)
        self._offsets = np.array([0.0, np.pi / 2.0])
        # Work arrays (the "Data"): rows past the last body / before the first joint stay zero.
        self._Z = np.ones((n, 1, 4))  # [1, sin, cos, phi]
        self._P = np.empty((n + 1, 4, 4))  # P[i] = E_1 ... E_i
        self._P[0] = np.eye(4)
        self._I_body = np.zeros((nb, 6, 6))
        self._I_body[:, :3, :3] = self._mass[:, None, None] * np.eye(3)
        self._I_comp = np.zeros((nb + 1, 6, 6))  # suffix sums of the world inertias
        self._VA = np.zeros((n + 1, 6, 2))  # prefix sums: [:, :, 0] velocity, [:, :, 1] accel.
        self._f_comp = np.zeros((nb + 1, 6))  # suffix sums of the body wrenches
        self._tau = np.zeros(n)

    # -- shared per-configuration pieces --------------------------------------------------

    def _kinematics(self, phi: np.ndarray) -> np.ndarray:
        """
        Fill the prefix products ``P`` (eq. 14) and return the spatial Jacobian, eqs. (20)–(22).

        :returns: ``J_s`` with one column per row, shape (n, 6).
        """
        n = self.n
        Z = self._Z
        np.sin(phi[:, None] + self._offsets, out=Z[:, 0, 1:3])
        Z[:, 0, 3] = phi
        P = self._P
        np.matmul(Z, self._G_exp, out=P[1:].reshape(n, 1, 16))
        Q = P[1:]
        d = 1
        while d < n:  # inclusive scan: Q[i] <- Q[i - d] Q[i]
            Q[d:] = Q[:-d] @ Q[d:]
            d *= 2
        R, p = P[:n, :3, :3], P[:n, :3, 3]
        RW = R @ self._xi_cols  # (n, 3, 2): [R v, R w]
        J = np.empty((n, 6))
        J[:, 3:] = RW[:, :, 1]
        J[:, :3] = RW[:, :, 0] + (((p @ self._L_hat).reshape(n, 3, 3)) @ RW[:, :, 1:])[:, :, 0]
        return J

    def _inertias(self) -> np.ndarray:
        """
        Fill the composite world inertias from ``P`` and return ``F_i = I^c_i J_i`` (CRBA).

        ``I^s_k = [[m, -m c~], [m c~, R I_k R^T - m c~ c~]]`` at the body's CoM ``c``.
        """
        nb = self.n_bodies
        Pk = self._P[self._body_l]
        R = Pk[:, :3, :3]
        c = (R @ self._c0[:, :, None])[:, :, 0] + Pk[:, :3, 3]
        mc = (c * self._mass[:, None]) @ self._L_hat
        mc = mc.reshape(nb, 3, 3)
        cx = (c @ self._L_hat).reshape(nb, 3, 3)
        I = self._I_body
        I[:, :3, 3:] = -mc
        I[:, 3:, :3] = mc
        I[:, 3:, 3:] = R @ self._I_com @ np.transpose(R, (0, 2, 1)) - mc @ cx
        np.cumsum(I[::-1], axis=0, out=self._I_comp[nb - 1::-1])
        return self._I_comp[self._first_body]

    def crba(self, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return ``J_s`` (n, 6), ``F`` (n, 6) and ``I^c_0`` (6, 6) (views of work arrays).

        ``F_i = I^c_i J_i`` (CRBA, Featherstone §6.2); ``I^c_0`` is the whole system's world
        inertia.
        """
        J = self._kinematics(phi)
        F = (self._inertias() @ J[:, :, None])[:, :, 0]
        return J, F, self._I_comp[0]

    def _rnea(self, J: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """
        Return the joint bias forces ``bar C dphi`` by RNEA with zero acceleration, eq. (48).

        Fills the prefix velocities ``V`` and accelerations ``A`` (``VA``) and the suffix sums
        of body wrenches ``f_comp`` (its row 0 is the total, the base's generalized force).
        """
        n, nb = self.n, self.n_bodies
        VA = self._VA
        np.cumsum(J * dphi[:, None], axis=0, out=VA[1:, :, 0])  # V_i: frame P_i's twist
        adV = (VA[:n, :, 0] @ self._G_ad).reshape(n, 6, 6)
        Jd = (adV @ J[:, :, None])[:, :, 0]  # d/dt J_i = ad_{V_i} J_i
        np.cumsum(Jd * dphi[:, None], axis=0, out=VA[1:, :, 1])
        VAk = VA[self._body_l]
        hk = self._I_body @ VAk  # [I V, I a]
        adT = (VAk[:, :, 0] @ self._G_adT).reshape(nb, 6, 6)
        f = hk[:, :, 1] + (adT @ hk[:, :, :1])[:, :, 0]  # I a - ad_V^T I V
        np.cumsum(f[::-1], axis=0, out=self._f_comp[nb - 1::-1])
        return np.einsum("ij,ij->i", J, self._f_comp[self._first_body])

    def mass(self, J: np.ndarray, F: np.ndarray) -> np.ndarray:
        """
        Return ``[J_i^T I^c_max(i,j) J_j]_ij + A`` (CRBA): ``bar M``, or its trailing block.

        ``A`` is the arm joints' armature on the diagonal
        (:func:`~spacemanip_ros.core.dynamics.add_armature`).
        """
        G = J @ F.T  # G_ij = J_i^T I^c_j J_j, valid for i <= j
        m = len(J)
        M = np.where(self._upper[-m:, -m:], G, G.T)
        if self._armature is not None:
            M[np.diag_indices(m)] += self._armature[-m:]
        return M

    def bias(self, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """Return ``bar C dphi`` (RNEA), shape (n,)."""
        J, _, _ = self.crba(phi)
        return self._rnea(J, dphi)

    def output_jacobian(self, phi: np.ndarray) -> np.ndarray:
        """Return ``J_N^b`` (eq. 27), shape (6, n)."""
        J = self._kinematics(phi)
        out = np.zeros((6, self.n))
        out[:, :self._out_l] = self._Ad_out_inv() @ J[:self._out_l].T
        return out

    def forward_dynamics(self, phi: np.ndarray, dphi: np.ndarray,
                         tau_arm: np.ndarray) -> np.ndarray:
        """Return ``ddphi`` of eq. (51): CRBA + RNEA + one solve."""
        J, F, _ = self.crba(phi)
        b = self._rnea(J, dphi)
        self._tau[6:] = tau_arm
        return np.linalg.solve(self.mass(J, F), self._tau - b)

    def control_terms(self, phi: np.ndarray, v: np.ndarray, mu: np.ndarray | None) -> tuple:
        """
        Return ``(M, h, J_star, out_bias, V_out, g_out, dphi, mu)``, see ``FastModel``.

        ``v`` is ``dq`` with ``mu`` given, or the measured ``dphi`` with ``mu=None``.
        """
        J, F, _ = self.crba(phi)
        Fm = F[6:]
        I0_inv = np.linalg.inv(self._I_comp[0])
        Y = np.empty((6, self.n_arm + 1))  # (I^c_0)^-1 [F_m^T, f_0] = [J_0 S, -J_0 ddtheta_0]
        Y[:, :-1] = I0_inv @ Fm.T
        if mu is None:
            dphi, mu = v.copy(), F.T @ v
        else:
            dphi = np.empty(self.n)
            dphi[6:] = v
            dphi[:6] = np.linalg.solve(J[:6].T, I0_inv @ mu - Y[:, :-1] @ v)
        b = self._rnea(J, dphi)
        Y[:, -1] = I0_inv @ self._f_comp[0]
        h = b[6:] - Fm @ Y[:, -1]
        M = self.mass(J[6:], Fm) - Fm @ Y[:, :-1]
        l = self._out_l
        Ad_inv = self._Ad_out_inv()
        X = np.empty((6, self.n_arm + 2))  # spatial [J_m - J_0 S, V_N, A_N + J_0 ddtheta_0]
        X[:, :-2] = -Y[:, :-1]
        X[:, :l - 6] += J[6:l].T
        X[:, -2:] = self._VA[l]
        X[:, -1] -= Y[:, -1]
        out = Ad_inv @ X
        return M, h, out[:, :-2], out[:, -1], out[:, -2], self._g_out, dphi, mu

    def _Ad_out_inv(self) -> np.ndarray:
        """Set ``g_out = P[l_N] g_N(0)`` (eq. 14) and return ``Ad_{g_out^-1}``, shape (6, 6)."""
        g = self._P[self._out_l] @ self._out_g0
        self._g_out = g
        Rt = g[:3, :3].T
        A = np.zeros((6, 6))
        A[:3, :3] = Rt
        A[3:, 3:] = Rt
        A[:3, 3:] = -Rt @ hat3(g[:3, 3])
        return A


#: The two backends of the fast route (values of ``dynamics`` that name one).
BACKENDS = ("numba", "numpy")


class FastModel:
    """
    The fast dynamic terms of one robot, the fast route of :mod:`~spacemanip_ros.core.model`.

    Constant model arrays plus work arrays (a Pinocchio-style Model/Data pair), with the
    kinematics computed once per call.

    Two backends compute the same algorithms: ``"numba"`` (compiled loops,
    :mod:`~spacemanip_ros.core.fast_numba`) and ``"numpy"`` (batched prefix/suffix sums,
    :class:`NumpyData`). Returned arrays never alias the work arrays. Not thread-safe: use one
    instance per thread.

    :param robot: The robot model (serial chain on a free-floating base).
    :param dynamics: ``"fast"`` (numba where it imports, else numpy), ``"numba"`` or
        ``"numpy"`` (see :data:`~spacemanip_ros.core.terms.DYNAMICS`); the resolved backend
        is the attribute ``dynamics``.
    """

    def __init__(self, robot: RobotModel, dynamics: str = "fast") -> None:
        self.dynamics = resolve_dynamics(dynamics, ("fast",) + BACKENDS)
        self.robot = robot
        self.n = robot.n_dof
        if self.dynamics == "numba":
            from .fast_numba import NumbaData

            self._data = NumbaData(robot)
        else:
            self._data = NumpyData(robot)
        self._rot = int(robot.base_rot_index)

    def _vec(self, x: np.ndarray, size: int, name: str) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape != (size,):
            raise ValueError(f"{name} has shape {x.shape}, expected ({size},)")
        return x

    def _check_base(self, phi: np.ndarray) -> None:
        """Refuse a base pose where ``bar J_0^s`` (eq. 62) is singular.

        :raises SingularBaseError: Where the base Euler angles are singular.
        """
        if abs(np.cos(phi[self._rot])) < BASE_SINGULARITY_COS:
            raise SingularBaseError(float(phi[self._rot]))

    def mass_matrix(self, phi: np.ndarray) -> np.ndarray:
        """Return ``bar M(phi)`` (eqs. 34–39) by CRBA, plus the armature, shape (n, n)."""
        J, F, _ = self._data.crba(self._vec(phi, self.n, "phi"))
        return self._data.mass(J, F)

    def bias(self, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """Return ``bar C(phi, dphi) dphi`` (eq. 48) by RNEA, shape (n,)."""
        return self._data.bias(self._vec(phi, self.n, "phi"), self._vec(dphi, self.n, "dphi"))

    def output_jacobian(self, phi: np.ndarray) -> np.ndarray:
        """Return the output frame's body Jacobian ``J_N^b`` (eq. 27), shape (6, n)."""
        return self._data.output_jacobian(self._vec(phi, self.n, "phi"))

    def momentum(self, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """
        Return the total spatial momentum ``[linear; angular about the origin]``, eq. (65).

        ``P^s = sum_k I^s_k V_k = sum_i F_i dphi_i`` (eqs. 58–60); unlike eq. (65) it needs no
        inverse of the base Jacobian, so it is defined at the Euler singularity too.
        """
        _, F, _ = self._data.crba(self._vec(phi, self.n, "phi"))
        return F.T @ self._vec(dphi, self.n, "dphi")

    def momentum_map(self, phi: np.ndarray, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Return ``S = H_o^-1 H_om`` (eq. 69) and ``B = H_o^-1 (bar J_0^s)^T mu`` (eq. 70).

        With ``H_o = J_0^T I^c_0 J_0`` and ``H_om = J_0^T F_m^T``: one 6x6 solve with
        ``I^c_0 J_0`` for both. On the level set ``dtheta = B - S dq`` (eq. 68).

        :raises SingularBaseError: Where the base Euler angles are singular.
        """
        phi = self._vec(phi, self.n, "phi")
        self._check_base(phi)
        J, F, I0 = self._data.crba(phi)
        rhs = np.empty((6, self.n - 5))
        rhs[:, 0] = self._vec(mu, 6, "mu")
        rhs[:, 1:] = F[6:].T
        X = np.linalg.solve(I0 @ J[:6].T, rhs)
        return X[:, 1:], X[:, 0]

    def substeps(self, dissipation: tuple = ()) -> Callable | None:
        """
        Return the compiled sub-step loop of the plant, or None on the numpy backend.

        ``substeps(state, phi, dphi, tau_arm, h, n_sub, mu, project) -> code`` takes ``n_sub``
        RK4 steps of ``h`` of eq. (51) in one compiled call, each projected onto the momentum
        level set ``mu`` (eq. 68) when ``project``, writes ``[phi; dphi]`` into ``state``
        (2, n) and returns one of :mod:`~spacemanip_ros.core.integrator`'s ``STEP_*`` codes
        (``STEP_SINGULAR_BASE`` at the base Euler singularity). ``dissipation`` is ``()`` or
        the arm joints' ``(damping, friction, v_friction)``
        (:attr:`~spacemanip_ros.core.plant.Plant.dissipation`). It shares this model's work
        arrays (:class:`~spacemanip_ros.core.plant.Plant` owns its model).
        """
        if self.dynamics != "numba":
            return None
        return self._data.substeps(self._rot, BASE_SINGULARITY_COS, dissipation)

    def step_arrays(self) -> tuple | None:
        """
        Return this robot's arrays for compiled callers, None on the numpy backend.

        ``(rot, cos_min, out_l, out_g0) + dyn_args``: the base Euler angle's index and singular
        bound, the output frame and ``NumbaData.dyn_args``, the argument order of
        :func:`~spacemanip_ros.core.control_step_numba.controller_step`'s ``model``. The
        work arrays among them are this model's: one caller at a time.
        """
        if self.dynamics != "numba":
            return None
        return (self._rot, BASE_SINGULARITY_COS, *self._data.out, *self._data.dyn_args)

    def forward_dynamics(self, phi: np.ndarray, dphi: np.ndarray,
                         tau_arm: np.ndarray) -> np.ndarray:
        """
        Return ``ddphi`` of eq. (51) with ``tau = [0; tau_m]``: CRBA + RNEA, one solve.

        Drop-in for ``Plant(forward=...)``.
        """
        return self._data.forward_dynamics(self._vec(phi, self.n, "phi"),
                                           self._vec(dphi, self.n, "dphi"),
                                           self._vec(tau_arm, self.n - 6, "tau_arm"))

    def control_terms(self, phi: np.ndarray, dq: np.ndarray, mu: np.ndarray) -> ControlTerms:
        """
        Return :class:`ControlTerms` (eqs. 68, 83–91) from the full dynamics on the level set.

        With ``H_o = J_0^T I^c_0 J_0``, ``H_om = J_0^T F_m^T`` and ``b = bar C dphi`` (RNEA at
        the level-set velocity ``dphi``, eq. 68), the base rows give ``J_0 ddtheta =
        -(I^c_0)^-1 (F_m^T ddq + f_0)`` with ``f_0`` the total bias wrench, so
        ``M = H_m - F_m (I^c_0)^-1 F_m^T`` (84), ``h = C dq + E = b_m - F_m (I^c_0)^-1 f_0``
        (83), ``J* = Ad^-1 (J^s_m - (I^c_0)^-1 F_m^T)`` (90), ``V_out = Ad^-1 V_N`` (89) and
        the output bias (91) is ``Ad^-1 (A_N - (I^c_0)^-1 f_0)``, ``A_N`` the output frame's
        velocity-product acceleration and ``Ad^-1 = Ad_{g_out^-1}``.

        :param phi: Generalized coordinates, shape (n_dof,).
        :param dq: Arm joint velocities, shape (n_arm,).
        :param mu: Total spatial momentum ``[linear; angular]``, shape (6,).
        :raises SingularBaseError: Where the base Euler angles are singular.
        """
        phi = self._vec(phi, self.n, "phi")
        self._check_base(phi)
        M, h, J_star, out_bias, V_out, g_out, dphi, _ = self._data.control_terms(
            phi, self._vec(dq, self.n - 6, "dq"), self._vec(mu, 6, "mu"))
        return ControlTerms(M=M, h=h, J_star=J_star, out_bias=out_bias, V_out=V_out,
                            g_out=g_out, dphi=dphi)

    def control_terms_measured(self, phi: np.ndarray,
                               dphi: np.ndarray) -> tuple[np.ndarray, ControlTerms]:
        """
        Return ``(mu, terms)`` for a measured state, from one kinematics pass.

        ``mu`` is the momentum of ``dphi`` with this model (eq. 65, as :meth:`momentum`) and
        ``terms`` are :meth:`control_terms` on its level set, on which ``dphi`` lies by
        construction.

        :raises SingularBaseError: Where the base Euler angles are singular.
        """
        phi = self._vec(phi, self.n, "phi")
        self._check_base(phi)
        M, h, J_star, out_bias, V_out, g_out, dphi, mu = self._data.control_terms(
            phi, self._vec(dphi, self.n, "dphi"), None)
        return mu, ControlTerms(M=M, h=h, J_star=J_star, out_bias=out_bias, V_out=V_out,
                                g_out=g_out, dphi=dphi)
