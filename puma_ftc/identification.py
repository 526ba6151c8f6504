"""A physically valid rigid chain whose dynamics equal the corrected Appendix A exactly.

The closed-form M(q) and G(q) do not fix every inertial parameter, and the ones they fix
cannot all be met with the tables' masses (derivation in ``docs/identification.md``).
This module writes down the chain we chose: it is the single source of the inertial
numbers in ``urdf/puma560_3dof.urdf`` and of the armature the loader sets.

Kinematics (what J(q) of Appendix A implies; z up, all link frames aligned at q = 0):

* joint 1 turns about z through the shoulder; the world origin is the shoulder point;
* joint 2 turns about y, placed at (0, d2, 0): the shoulder offset d2 runs along the
  joint-2 axis;
* joint 3 turns about y, at (l2, 0, 0) of link 2; the tool frame (wrist point) is at
  (l3, 0, 0) of link 3.

Writing S = Σ m r rᵀ for a link's second moments about its joint frame, matching the
corrected M and G term by term gives (subscripts are links):

* link 3 (with the tool lumped in): first moment h = ((m3/2 + mt) l3, 0, 0) from I4, I5 and
  G; S_xx = (I8 + I2)/2 and S_zz = (I8 − I2)/2 from M33 and the c23² term; no products.
  Its mass m' is free in M except through m' l2² and m' d2², and positive definiteness
  needs m' > h_x²/S_xx ≈ 10.49 kg (the tables give m3 + mt = 6.30 kg).
* link 2: first moment along x from G2 with the tool mass, none along z; the c2² term of
  M11 fixes S_xx − S_zz; the s2 term of M12 (I6) fixes d2 h_x + S_xy; M22 fixes
  S_xx + S_zz plus the joint-2 armature.
* the constant of M11 (I1) fixes link 1's I_zz plus everything else's constant plus the
  joint-1 armature; I9 − I8 fixes the joint-3 armature (I_M3 exactly).

What is left free we choose as documented in :class:`Choices`.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ._urdf_template import URDF_TEMPLATE
from .params import PAPER, PumaParams


@dataclass(frozen=True)
class Choices:
    """The inertial quantities M(q) and G(q) leave free, and the values we give them.

    ``m3_body``: mass of link 3 with the tool, kg. 12.0 kg is 14 % above the 10.49 kg
    lower bound, so link 3's central inertia is comfortably positive definite; the extra
    5.7 kg over the tables sits at the elbow (x = 0 of link 3), where it changes nothing
    but the m' l2², m' d2² terms that link 2 and the armature then absorb.
    ``m1``: link 1 mass (never enters the dynamics: link 1 only spins about its axis).
    ``sigma_x2``: link 2's central spread along the link (m); a uniform rod of length l2
    has l2/√12 (the default uses the paper's l2: give your own with other ``params``). ``sigma_y``: every link's central spread along its joint axis (m).
    ``Izz1``: link 1's central inertia about its axis, kg·m² (Table 4's I_yy1).
    """

    m3_body: float = 12.0
    m1: float = 10.0
    sigma_x2: float = PAPER.l2 / np.sqrt(12.0)
    sigma_y: float = 0.04
    Izz1: float = PAPER.Iyy1


@dataclass(frozen=True)
class LinkInertial:
    """A rigid body: ``mass`` (kg), ``com`` its centre of mass (x, y, z) in the link frame
    (m), and ``central_moments`` (Sxx, Syy, Szz), the diagonal of Σ m (r − c)(r − c)ᵀ
    along the link frame's axes (kg·m²); products of inertia are zero about the centre
    of mass for every link here."""

    mass: float
    com: tuple[float, float, float]
    central_moments: tuple[float, float, float]

    @property
    def rotational_inertia(self) -> np.ndarray:
        """Rotational inertia about the centre of mass: tr(S)·1 − S (diagonal here)."""
        s = np.asarray(self.central_moments)
        return np.diag(s.sum() - s)


@dataclass(frozen=True)
class Chain:
    """The identified chain: ``links`` (links 1, 2, 3, link 3 with the tool lumped in),
    ``armature`` (the three joint armatures, shape (3,), kg·m², joint 3's being I_M3),
    and the ``params`` and ``choices`` it was identified from."""

    links: tuple[LinkInertial, LinkInertial, LinkInertial]
    armature: np.ndarray
    params: PumaParams
    choices: Choices


def identify(params: PumaParams = PAPER, choices: Choices = Choices()) -> Chain:
    """The valid chain matching the corrected Appendix A for ``params`` (default the
    paper's) with the free quantities set by ``choices`` (see module docstring).

    Raises ValueError if a parameter or choice is not a finite number, ``m2`` or
    ``m3_body`` is not positive, link 2 is left without a first moment, or the choices
    leave a link's central second moments or an armature non-positive."""
    for obj in (params, choices):
        for f in fields(obj):
            value = getattr(obj, f.name)
            if isinstance(value, (bool, np.bool_)) or np.ndim(value) != 0 \
                    or np.asarray(value).dtype.kind not in "iuf" or not np.isfinite(value):
                raise ValueError(f"{type(obj).__name__}.{f.name} must be a finite number, got "
                                 f"{value!r}")
    for name, mass in (("PumaParams.m2", params.m2), ("Choices.m3_body", choices.m3_body)):
        if not mass > 0:
            raise ValueError(f"{name} must be positive (kg), got {mass!r}")
    p, k = params, params.constants()
    mt, d2, l2, l3 = p.mt, p.d2, p.l2, p.l3
    mb = choices.m3_body

    # Link 3 (+ tool): first moment and second moments about the elbow, from M and G.
    h3 = (0.5 * p.m3 + mt) * l3
    Sxx3_raw, Szz3 = 0.5 * (k.I8 + k.I2), 0.5 * (k.I8 - k.I2)
    Sxx3 = float(Sxx3_raw - h3**2 / mb)
    Syy3 = mb * choices.sigma_y**2
    link3 = LinkInertial(mb, (h3 / mb, 0.0, 0.0), (Sxx3, Syy3, Szz3))

    # Link 2: first moment from G with the tool mass; y offset of its centre from I6.
    h2 = (0.5 * p.m2 + p.m3 + mt) * l2 - mb * l2
    if h2 == 0.0:  # link 2's centre would sit on the shoulder axis: y2 below has no value
        raise ValueError(f"link 2 has no first moment: h2 = (m2/2 + m3 + mt - m3_body) l2 = 0 "
                         f"with m3_body = {mb!r}, l2 = {l2!r}")
    x2 = h2 / p.m2
    y2 = (k.I6 - d2 * (0.5 * p.m2 + p.m3 + mt) * l2) / h2
    Sxx2 = float(p.m2 * choices.sigma_x2**2)
    Szz2 = float(p.m2 * x2**2 + Sxx2 - (k.I3 - mb * l2**2))  # c2² term of M11
    Syy2 = p.m2 * choices.sigma_y**2
    link2 = LinkInertial(p.m2, (x2, y2, 0.0), (Sxx2, Syy2, Szz2))

    # Link 1: on its axis; I_zz from Table 4, spread chosen alike in x and y.
    Sxy1 = 0.5 * choices.Izz1
    link1 = LinkInertial(choices.m1, (0.0, 0.0, 0.0), (Sxy1, Sxy1, choices.m1 * choices.sigma_y**2))

    # Armature: what M's constants leave once the links are in.
    m11_const_23 = (Szz2 + p.m2 * (d2 + y2) ** 2 + Syy2  # link 2: Σ m z² + Σ m (d2 + y)²
                    + Szz3 + mb * d2**2 + Syy3)          # link 3 (centre on the axis)
    a1 = k.I1 - choices.Izz1 - m11_const_23
    a2 = k.I7 - k.I8 - mb * l2**2 - (p.m2 * x2**2 + Sxx2 + Szz2)
    a3 = k.I9 - k.I8
    for name, link in zip(("link 1", "link 2", "link 3"), (link1, link2, link3)):
        if min(link.central_moments) <= 0:
            raise ValueError(f"{name} is not physically valid with {choices}: central second "
                             f"moments {link.central_moments} must all be positive")
    if min(a1, a2, a3) <= 0:
        raise ValueError(f"armature {[a1, a2, a3]} must be positive; choices {choices}")
    return Chain((link1, link2, link3), np.array([a1, a2, a3]), params, choices)


def _fmt(x: float) -> str:
    return repr(float(x))


def _inertial_xml(link: LinkInertial) -> str:
    I = link.rotational_inertia
    c = " ".join(_fmt(v) for v in link.com)
    return (f'    <inertial>\n      <origin xyz="{c}" rpy="0 0 0"/>\n'
            f'      <mass value="{_fmt(link.mass)}"/>\n'
            f'      <inertia ixx="{_fmt(I[0, 0])}" ixy="0" ixz="0" iyy="{_fmt(I[1, 1])}" '
            f'iyz="0" izz="{_fmt(I[2, 2])}"/>\n    </inertial>\n')


def urdf_text(chain: Chain) -> str:
    """The URDF of the 3-DOF PUMA 560 for ``chain`` (see ``urdf/puma560_3dof.urdf``)."""
    p = chain.params
    l1, l2, l3 = chain.links
    return URDF_TEMPLATE.format(
        d2=_fmt(p.d2), l2=_fmt(p.l2), l3=_fmt(p.l3),
        half_l2=_fmt(p.l2 / 2), half_l3=_fmt(p.l3 / 2),
        inertial1=_inertial_xml(l1), inertial2=_inertial_xml(l2), inertial3=_inertial_xml(l3),
        armature=" ".join(f"{a:.6g}" for a in chain.armature),
        m3_body=_fmt(chain.choices.m3_body),
    )


def main(argv=None) -> int:
    """``python -m puma_ftc.identification [--write PATH]``: print or write the URDF.

    ``argv`` is the argument list (default None: ``sys.argv[1:]``); returns 0."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", type=Path, help="write the URDF to this path")
    args = ap.parse_args(argv)
    text = urdf_text(identify())
    if args.write:
        try:
            args.write.write_text(text)
        except OSError as exc:
            ap.error(f"--write {args.write}: {exc.strerror or exc}")
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
