"""Appendix A of the paper: closed-form M(q), Vm(q, q̇)q̇, G(q), J(q) of the 3-DOF PUMA 560.

This module is the reference the Pinocchio model is checked against. It offers the
appendix **as printed** and **corrected**; each correction is one named flag of
:class:`Errata` (evidence and magnitudes in ``docs/errata.md``):

``m11_uses_I3``
    M11 must read I1 + I2·c23² + **I3**·c2² + I4·c2·c23; the print has I2 twice.
``m12_uses_s2``
    Row 1 must read M12 = I5·s23 + I6·**s2**, as row 2 does; the print has I6·s23 in
    row 1, so the printed M is not symmetric.
``gravity_with_tool``
    The printed G(q) omits the tool mass m_t that M(q) contains (I1-I5, I7 and I8 carry
    m_t at the wrist point; I6 does not, erratum A8). With it, G_tool = G_printed + m_t Jᵀ(q) g (the m_t g l3 c23 part is
    forced by M; the m_t g l2 c2 part on joint 2 is a reading, erratum A3).
``payload_jdot``
    Eqs. (3), (4), (6) print m0·Jᵀ·q̇ where Eq. (2) gives m0·Jᵀ·J̇·q̇.
``single_gravity``
    Eq. (6) subtracts G(q) twice.

Two printed inconsistencies are named but not corrected, since M(q) as printed is the
paper's model: Table 4's link-3 row in another frame (A7,
:meth:`~puma_ftc.params.PumaParams.link3_axes_swapped`) and I6 without the tool's
m_t·l2·d2 (A8).

Every function takes joint arrays whose last axis has length 3 and broadcasts over any
leading (batch) axes: ``q`` of shape (3,) gives M of shape (3, 3); (N, 3) gives (N, 3, 3).
Units: rad, rad/s, rad/s², N·m, m, kg.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from ._numbers import check_bool, number_array, real_array
from .params import PAPER, InertiaConstants, PumaParams


@dataclass(frozen=True)
class Errata:
    """Which printed typos of Appendix A / Section 2 to correct (True = corrected).

    One flag per erratum of the module docstring, each True by default:
    ``m11_uses_I3`` (I3·c2² in M11), ``m12_uses_s2`` (I6·s2 in row 1 of M12),
    ``gravity_with_tool`` (m_t in G), ``payload_jdot`` (m0·Jᵀ·J̇·q̇ in Eqs. (3), (4), (6))
    and ``single_gravity`` (G subtracted once, not twice as in Eq. (6)); the last two act
    only on the forward dynamics. :meth:`printed` turns every flag off.
    """

    m11_uses_I3: bool = True
    m12_uses_s2: bool = True
    gravity_with_tool: bool = True
    payload_jdot: bool = True
    single_gravity: bool = True

    def __post_init__(self):
        for f in fields(self):  # "no" would count as corrected
            object.__setattr__(self, f.name, check_bool(getattr(self, f.name), f.name))

    @classmethod
    def printed(cls) -> "Errata":
        """Everything exactly as printed in the paper."""
        return cls(**{f.name: False for f in fields(cls)})


CORRECTED = Errata()
PRINTED = Errata.printed()


def check_joint_array(x, name: str, n: int = 3) -> np.ndarray:
    """Return ``x`` as a float array whose last axis has length ``n`` (default 3).

    Raises ValueError, naming the argument as ``name`` (e.g. ``"q"``), if it is not numbers
    (strings, bools, None, complex: numpy would read "0" and True as numbers, and drop
    an imaginary part), the last axis has another length, ``x`` is a scalar, or it
    contains NaN or inf.
    """
    if isinstance(x, np.ndarray) and x.dtype.kind == "f":  # the usual case, kept fast
        a = x.astype(float, copy=False)
    else:
        a = number_array(x, name, "an array of numbers")
    if a.ndim == 0 or a.shape[-1] != n:
        raise ValueError(f"{name} must have last dimension {n}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf: {a}")
    return a


def _joint_arrays(m0=None, **named) -> list[np.ndarray]:
    """Each ``name=value`` through :func:`check_joint_array`, in order, then ``m0`` (if
    given) through :func:`check_mass`; ValueError naming them if their batch shapes (all
    but the last axis of a joint array, all of m0's) do not broadcast together."""
    arrays = [check_joint_array(value, name) for name, value in named.items()]
    batches = {name: a.shape[:-1] for name, a in zip(named, arrays)}
    if m0 is not None:
        arrays.append(check_mass(m0))
        batches["m0"] = arrays[-1].shape
    try:
        np.broadcast_shapes(*batches.values())
    except ValueError:
        shapes = ", ".join(f"{name} of batch shape {b}" for name, b in batches.items())
        raise ValueError(f"{shapes}: these do not broadcast together (one state per row: as "
                         "many rows each, or one)") from None
    return arrays


def _trig(q: np.ndarray):
    """(c1, s1, c2, s2, c3, s3, c23, s23) of Appendix A, each of q's batch shape."""
    c, s = np.cos(q), np.sin(q)
    q23 = q[..., 1] + q[..., 2]
    return (c[..., 0], s[..., 0], c[..., 1], s[..., 1], c[..., 2], s[..., 2],
            np.cos(q23), np.sin(q23))


def _matrix(rows) -> np.ndarray:
    """Stack a 3×3 nested list of arrays of one common shape (q's batch shape, every entry
    being computed from q) into shape (..., 3, 3)."""
    return np.moveaxis(np.array(rows, dtype=float), (0, 1), (-2, -1))


class ClosedForm:
    """Appendix A for given parameters and errata.

    ``params`` (:class:`PumaParams`, default the paper's ``PAPER``) gives the masses,
    lengths and I1…I9; ``errata`` (:class:`Errata`, default ``CORRECTED``) the typos to
    correct. ``ClosedForm()`` is the corrected model with the paper's parameters;
    ``ClosedForm(errata=PRINTED)`` is the appendix exactly as printed.

    Each public method validates its input and evaluates the trigonometric terms once;
    the formulas themselves are in the private methods taking those terms (``T``).
    """

    def __init__(self, params: PumaParams = PAPER, errata: Errata = CORRECTED):
        if not isinstance(params, PumaParams):
            raise ValueError(f"params must be a PumaParams, got {params!r}")
        if not isinstance(errata, Errata):  # else an AttributeError at the first step
            raise ValueError(f"errata must be an Errata (CORRECTED, PRINTED or Errata(...)), "
                             f"got {errata!r}")
        self.params = params
        self.errata = errata
        self.k: InertiaConstants = params.constants()
        self._g_vec = np.array([0.0, 0.0, params.g])

    def meta(self) -> dict:
        """What a trace records of this model: its errata flags, and its parameters
        (``"paper"`` for Tables 2-4, else every field of :class:`PumaParams`)."""
        return {"errata": asdict(self.errata),
                "params": "paper" if self.params == PAPER else asdict(self.params)}

    # Public API: validate, then evaluate.

    def inertia(self, q) -> np.ndarray:
        """M(q), Appendix A."""
        return self._inertia(_trig(check_joint_array(q, "q")))

    def coriolis(self, q, dq) -> np.ndarray:
        """Vm(q, q̇)·q̇, Appendix A, for ``q`` [rad] and ``dq`` = q̇ [rad/s]; N·m
        (printed correctly: it is the Christoffel vector of the corrected M)."""
        q, dq = _joint_arrays(q=q, dq=dq)
        return self._coriolis(_trig(q), dq)

    def gravity(self, q) -> np.ndarray:
        """G(q), Appendix A; with ``errata.gravity_with_tool`` plus m_t·Jᵀ(q)·g."""
        return self._gravity(_trig(check_joint_array(q, "q")))

    def tool_gravity(self, q) -> np.ndarray:
        """The tool mass's gravity torque the printed G leaves out: m_t·Jᵀ(q)·g,
        i.e. [0, −m_t g (l2 c2 + l3 c23), −m_t g l3 c23]."""
        return self._tool_gravity(_trig(check_joint_array(q, "q")))

    def jacobian(self, q) -> np.ndarray:
        """J(q): linear velocity of the wrist point in the base frame, Appendix A."""
        return self._jacobian(_trig(check_joint_array(q, "q")))

    def position(self, q) -> np.ndarray:
        """Wrist-point position whose derivative is J(q); origin at the shoulder (the
        intersection of the joint-1 and joint-2 axes), z up."""
        c1, s1, c2, s2, c3, s3, c23, s23 = _trig(check_joint_array(q, "q"))
        p = self.params
        a = p.l2 * c2 + p.l3 * c23
        b = p.l2 * s2 + p.l3 * s23
        return np.stack([c1 * a - p.d2 * s1, s1 * a + p.d2 * c1, -b], axis=-1)

    def jacobian_dot_qdot(self, q, dq) -> np.ndarray:
        """J̇(q, q̇)·q̇ for ``q`` [rad], ``dq`` = q̇ [rad/s]: the wrist-point acceleration
        at q̈ = 0, m/s²."""
        q, dq = _joint_arrays(q=q, dq=dq)
        return self._jacobian_dot_qdot(_trig(q), dq)

    def payload_torque(self, q, dq, ddq, m0) -> np.ndarray:
        """u_m0 = m0 Jᵀ(q) [J(q) q̈ + J̇(q, q̇) q̇ + g], Eq. (2), g = [0 0 9.81]ᵀ.

        ``q`` [rad], ``dq`` = q̇ [rad/s], ``ddq`` = q̈ [rad/s²]; ``m0`` the payload mass
        [kg], a scalar or one per batch row. Returns N·m.
        """
        q, dq, ddq, m0 = _joint_arrays(q=q, dq=dq, ddq=ddq, m0=m0)
        T = _trig(q)
        return self._payload_torque(T, self._jacobian(T), dq, ddq, m0)

    def inverse_dynamics(self, q, dq, ddq, m0=0.0) -> np.ndarray:
        """u = M q̈ + Vm q̇ + G + u_m0, Eq. (1) with Eq. (2).

        ``q`` [rad], ``dq`` = q̇ [rad/s], ``ddq`` = q̈ [rad/s²]; ``m0`` the payload mass
        [kg], default 0. Returns N·m.
        """
        q, dq, ddq, m0 = _joint_arrays(q=q, dq=dq, ddq=ddq, m0=m0)
        T = _trig(q)
        return (_matvec(self._inertia(T), ddq) + self._coriolis(T, dq) + self._gravity(T)
                + self._payload_torque(T, self._jacobian(T), dq, ddq, m0))

    def forward_dynamics(self, q, dq, u, m0=0.0) -> np.ndarray:
        """q̈ of Eq. (3)/(4): [M + m0 JᵀJ]⁻¹ [u − Vm q̇ − G − m0 Jᵀ J̇ q̇ − m0 Jᵀ g].

        ``q`` [rad], ``dq`` = q̇ [rad/s], ``m0`` the payload mass [kg] (default 0); returns
        q̈ [rad/s²]. ``u`` [N·m] is the torque the actuators actually apply (u_f = u + U0
        of Eq. (5) under a fault). As printed (``payload_jdot=False``) the term
        m0 Jᵀ J̇ q̇ reads m0 Jᵀ q̇; with ``single_gravity=False`` G is subtracted twice, as
        in Eq. (6).
        """
        q, dq, u, m0 = _joint_arrays(q=q, dq=dq, u=u, m0=m0)
        return self._forward(_trig(q), dq, u, m0)

    def _forward(self, T, dq, u, m0):
        """q̈ of :meth:`forward_dynamics` from checked arrays (``T`` = ``_trig(q)``); the
        closed-form plant calls it unchecked."""
        Mp, rhs = self._forward_terms(T, dq, u, m0)
        return np.linalg.solve(Mp, rhs[..., None])[..., 0]

    def kinetic_energy(self, q, dq) -> np.ndarray:
        """½ q̇ᵀ M(q) q̇ for ``q`` [rad] and ``dq`` = q̇ [rad/s], in joules."""
        q, dq = _joint_arrays(q=q, dq=dq)
        return 0.5 * np.einsum("...i,...ij,...j->...", dq, self.inertia(q), dq)

    # Appendix A, term by term.

    def _forward_terms(self, T, dq, u, m0):
        """(M + m0 JᵀJ, u − Vm q̇ − G − m0 Jᵀ(J̇ q̇ + g)) of Eq. (3), errata applied; the
        batched loop (``puma_ftc.batch``) solves the same terms its own way."""
        m0 = m0[..., None]
        J = self._jacobian(T)
        Jt = np.swapaxes(J, -1, -2)
        Mp = self._inertia(T) + m0[..., None] * (Jt @ J)
        jdq = self._jacobian_dot_qdot(T, dq) if self.errata.payload_jdot else dq
        G = self._gravity(T) * (1 if self.errata.single_gravity else 2)
        return Mp, u - self._coriolis(T, dq) - G - m0 * _matvec(Jt, jdq + self._g_vec)

    def _inertia(self, T) -> np.ndarray:
        k, er = self.k, self.errata
        c1, s1, c2, s2, c3, s3, c23, s23 = T
        m11 = k.I1 + k.I2 * c23**2 + (k.I3 if er.m11_uses_I3 else k.I2) * c2**2 \
            + k.I4 * c2 * c23
        m12_row1 = k.I5 * s23 + k.I6 * (s2 if er.m12_uses_s2 else s23)
        m12_row2 = k.I5 * s23 + k.I6 * s2
        m13 = k.I5 * s23
        m22 = k.I7 + k.I4 * c3
        m23 = k.I8 + 0.5 * k.I4 * c3
        return _matrix([[m11, m12_row1, m13],
                        [m12_row2, m22, m23],
                        [m13, m23, k.I9 + 0 * c1]])

    def _coriolis(self, T, dq) -> np.ndarray:
        k = self.k
        c1, s1, c2, s2, c3, s3, c23, s23 = T
        d1, d2, d3 = dq[..., 0], dq[..., 1], dq[..., 2]
        vm1 = (-(2 * (k.I3 * s2 * c2 + k.I2 * s23 * c23) + k.I4 * (c2 * s23 + s2 * c23)) * d1 * d2
               - (2 * k.I2 * s23 * c23 + k.I4 * c2 * s23) * d1 * d3
               + (k.I6 * c2 + k.I5 * c23) * d2**2 + (2 * k.I5 * c23) * d2 * d3
               + (k.I5 * c23) * d3**2)
        vm2 = ((k.I3 * c2 * s2 + k.I2 * c23 * s23 + 0.5 * k.I4 * (s2 * c23 + c2 * s23)) * d1**2
               - (k.I4 * s3) * d2 * d3 - (0.5 * k.I4 * s3) * d3**2)
        vm3 = (k.I2 * s23 * c23 + 0.5 * k.I4 * c2 * s23) * d1**2 + (0.5 * k.I4 * s3) * d2**2
        return np.stack(np.broadcast_arrays(vm1, vm2, vm3), axis=-1)

    def _gravity(self, T) -> np.ndarray:
        p = self.params
        c1, s1, c2, s2, c3, s3, c23, s23 = T
        g2 = -(p.m3 * p.l2 + 0.5 * p.m2 * p.l2) * p.g * c2 - 0.5 * p.m3 * p.l3 * p.g * c23
        g3 = -0.5 * p.m3 * p.l3 * p.g * c23
        G = np.stack([0 * c1, g2, g3], axis=-1)
        if self.errata.gravity_with_tool:
            G = G + self._tool_gravity(T)
        return G

    def _tool_gravity(self, T) -> np.ndarray:
        p = self.params
        c1, s1, c2, s2, c3, s3, c23, s23 = T
        return np.stack([0 * c1, -p.mt * p.g * (p.l2 * c2 + p.l3 * c23),
                         -p.mt * p.g * p.l3 * c23], axis=-1)

    def _jacobian(self, T) -> np.ndarray:
        p = self.params
        c1, s1, c2, s2, c3, s3, c23, s23 = T
        a = p.l2 * c2 + p.l3 * c23
        b = p.l2 * s2 + p.l3 * s23
        return _matrix([[-s1 * a - p.d2 * c1, -c1 * b, -c1 * (p.l3 * s23)],
                        [c1 * a - p.d2 * s1, -s1 * b, -s1 * (p.l3 * s23)],
                        [0 * c1, -a, -(p.l3 * c23)]])

    def _jacobian_dot_qdot(self, T, dq) -> np.ndarray:
        p = self.params
        c1, s1, c2, s2, c3, s3, c23, s23 = T
        w1, w2, w23 = dq[..., 0], dq[..., 1], dq[..., 1] + dq[..., 2]
        a = p.l2 * c2 + p.l3 * c23
        a_dot = -(p.l2 * s2 * w2 + p.l3 * s23 * w23)
        a_ddot = -(p.l2 * c2 * w2**2 + p.l3 * c23 * w23**2)
        b_ddot = -(p.l2 * s2 * w2**2 + p.l3 * s23 * w23**2)
        x = -c1 * w1**2 * a - 2 * s1 * w1 * a_dot + c1 * a_ddot + p.d2 * s1 * w1**2
        y = -s1 * w1**2 * a + 2 * c1 * w1 * a_dot + s1 * a_ddot - p.d2 * c1 * w1**2
        return np.stack([x, y, -b_ddot], axis=-1)

    def _payload_torque(self, T, J, dq, ddq, m0) -> np.ndarray:
        acc = _matvec(J, ddq) + self._jacobian_dot_qdot(T, dq) + self._g_vec
        return np.asarray(m0)[..., None] * _matvec(np.swapaxes(J, -1, -2), acc)


def check_mass(m0) -> np.ndarray:
    """Return the payload mass ``m0`` [kg] (scalar or batch) as a float array; raise
    ValueError if any value is negative, NaN or inf."""
    m = np.asarray(m0, dtype=float) if type(m0) in (float, int) else real_array(m0)  # not "5"
    if m is None:
        raise ValueError(f"payload mass must be a number or numbers [kg], got {m0!r}")
    if not np.all(np.isfinite(m)):
        raise ValueError(f"payload mass must be finite, got {m0}")
    if np.any(m < 0):
        raise ValueError(f"payload mass must be non-negative, got {m0} kg")
    return m


def _matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    return (A @ x[..., None])[..., 0]
