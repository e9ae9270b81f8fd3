"""The rigid rotor platform in six DOFs: the mass matrix, the rotor's unbalance and its
gyroscopic terms (numpy only).

DOFs at the base point B (the soil's reference point: the cap centre at the soil
surface), axes x, y horizontal and z up, right-handed: ``q = (ux, uy, uz, rx, ry, rz)``
[m, rad], small rotations ``phi = (rx, ry, rz)``.  A point at ``c`` from B moves by
``u + phi x c``.

**Mass matrix** about B, summed over the rigid bodies (foundation and rotor), each of
mass ``m``, centre ``c`` and inertia ``I_c`` about its own centre::

    M = sum [[m I, -m [c]x], [m [c]x, I_c + m (c.c I - c c^T)]],

``[c]x`` the cross-product matrix (``[c]x v = c x v``): the kinetic energy of the
velocity ``u' - c x phi'`` of every point (docs/theory.md).

**Unbalance** of a rotor of mass ``m_r``, eccentricity ``e_r`` at ``r_R`` with the
horizontal spin axis ``a`` (``e1 = a x e_z``), angle ``psi``, speed ``omega``,
acceleration ``beta``::

    F = m_r e_r [(beta sin psi + omega^2 cos psi) e1 + (beta cos psi - omega^2 sin psi) e_z],
    F_rotor = [F; r_R x F]   (force at the rotor's centre, its moment about B).

``a = e_y`` gives ``e1 = e_x``: the paper's ``f_u`` along x and ``f_w`` along z, and
``M_y = h_r f_u`` (eq. 19-20).

**Gyroscopic terms**: the spin's angular momentum ``J_p omega a`` turns with the platform;
its rate adds ``J_p omega (phi' x a) + J_p beta a`` to the rotational rows, so

    M q'' + G(omega) q' + f_soil = F_rotor - [0; J_p beta a],
    G(omega) = [[0, 0], [0, -J_p omega [a]x]]     (skew: it does no work).

``J_p = 0`` (the default, as in the paper) leaves the platform without them.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from dataclasses import dataclass

import numpy as np

from .errors import SSIError

#: the six DOFs of the platform and the soil, in their order (ports of the FMUs)
DOFS = ("ux", "uy", "uz", "rx", "ry", "rz")


class PlatformFileError(SSIError, ValueError):
    """A platform file that cannot describe a rigid platform; the message names the key."""


def skew(c) -> np.ndarray:
    """The cross-product matrix ``[c]x`` (3 x 3) with ``[c]x v = c x v``."""
    x, y, z = (float(v) for v in c)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@dataclass(frozen=True)
class Body:
    """A rigid body: ``mass`` [kg], ``centre`` (3,) [m] from B, ``inertia`` (3, 3)
    [kg m^2] about its own centre."""

    mass: float
    centre: tuple
    inertia: tuple

    def mass_matrix(self) -> np.ndarray:
        """Its 6 x 6 mass matrix about B (module docstring)."""
        m, c = self.mass, np.asarray(self.centre, float)
        C = skew(c)
        M = np.zeros((6, 6))
        M[:3, :3] = m * np.eye(3)
        M[:3, 3:] = -m * C
        M[3:, :3] = m * C
        M[3:, 3:] = np.asarray(self.inertia, float) + m * (c @ c * np.eye(3) - np.outer(c, c))
        return M


@dataclass(frozen=True)
class Rotor:
    """The rotor: a rigid body that spins about ``axis`` (a horizontal unit vector)
    with ``eccentricity`` [m] of its mass and ``polar_inertia`` [kg m^2] about the
    axis for the gyroscopic terms."""

    body: Body
    axis: tuple
    eccentricity: float
    polar_inertia: float = 0.0

    @property
    def e1(self) -> np.ndarray:
        """``a x e_z``: the horizontal direction of the unbalance force at psi = 0."""
        return np.cross(np.asarray(self.axis, float), [0.0, 0.0, 1.0])

    def unbalance(self, omega, beta, psi) -> np.ndarray:
        """The generalized unbalance force ``[F; r_R x F]`` about B, shape ``(..., 6)``
        for arrays ``omega`` [rad/s], ``beta`` [rad/s^2], ``psi`` [rad] of one shape; the
        drive's reaction ``-[0; J_p beta a]`` included."""
        omega, beta, psi = np.broadcast_arrays(*(np.asarray(v, float)
                                                 for v in (omega, beta, psi)))
        me = self.body.mass * self.eccentricity
        h = me * (beta * np.sin(psi) + omega ** 2 * np.cos(psi))
        v = me * (beta * np.cos(psi) - omega ** 2 * np.sin(psi))
        F = h[..., None] * self.e1 + v[..., None] * np.array([0.0, 0.0, 1.0])
        r = np.asarray(self.body.centre, float)
        a = np.asarray(self.axis, float)
        moment = np.cross(r, F) - self.polar_inertia * beta[..., None] * a
        return np.concatenate([F, moment], axis=-1)

    def gyroscopic(self, omega: float) -> np.ndarray:
        """``G(omega)`` (6 x 6, skew): the rotational rows ``J_p omega (phi' x a) =
        -J_p omega [a]x phi'``."""
        G = np.zeros((6, 6))
        G[3:, 3:] = -self.polar_inertia * float(omega) * skew(self.axis)
        return G


@dataclass(frozen=True)
class RigidPlatform:
    """Foundation and rotor about the base point B (module docstring)."""

    foundation: Body
    rotor: Rotor

    def mass_matrix(self) -> np.ndarray:
        """``M`` (6 x 6) about B: both bodies', the rotor's own inertia included."""
        return self.foundation.mass_matrix() + self.rotor.body.mass_matrix()

    def with_rotor(self, position=None, axis=None) -> RigidPlatform:
        """The same platform with the rotor moved to ``position`` (3,) [m] and/or its
        spin axis turned to ``axis`` (a horizontal unit vector); the rotor's own inertia
        turns with the axis, about z: ``I' = R I R^T``, ``R`` the rotation about z that
        takes the old axis to the new one."""
        body, rotor = self.rotor.body, self.rotor
        pos = tuple(float(v) for v in (position if position is not None else body.centre))
        inertia = np.asarray(body.inertia, float)
        new_axis = tuple(float(v) for v in (axis if axis is not None else rotor.axis))
        if axis is not None:
            a0, a1 = np.asarray(rotor.axis, float), np.asarray(new_axis, float)
            if abs(np.linalg.norm(a1) - 1.0) > 1e-9 or abs(a1[2]) > 1e-9:
                raise PlatformFileError(f"rotor axis {list(new_axis)} must be a horizontal "
                                        "unit vector")
            ang = math.atan2(a0[0] * a1[1] - a0[1] * a1[0], a0 @ a1)
            c, s = math.cos(ang), math.sin(ang)
            R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            inertia = R @ inertia @ R.T
        return RigidPlatform(self.foundation,
                             Rotor(Body(body.mass, pos, tuple(map(tuple, inertia.tolist()))),
                                   new_axis, rotor.eccentricity, rotor.polar_inertia))

    def scaled(self, L: float) -> ScaledPlatform:
        """This platform on the soil model's selectively scaled DOFs (rotations times
        ``L`` [m]): :class:`ScaledPlatform`."""
        return ScaledPlatform(self, float(L))

    @classmethod
    def paper(cls) -> RigidPlatform:
        """The paper's platform in 3D (Cazzani & Ruge 2013, section 4).

        Its planar data (rotor 6000 kg at h_r = 5 m, J_r = 196000 kg m^2 and slab 18000 kg,
        0.4 m thick, J_f = 59960 kg m^2 about the base) fix the inertias about y: the
        rotor's own ``J_r - m_r h_r^2`` = 46000, the slab's ``J_f - m_f (h_f/2)^2`` =
        59240 kg m^2.  The paper gives nothing out of its plane; the default takes the slab
        square in plan (``I_xx = I_yy``, ``I_zz = 2 I_yy - m_f h_f^2 / 6``) and the rotor
        a thin disc spinning about y (``I_xx = I_zz = I_yy / 2``), with no gyroscopic term
        (``J_p = 0``, as in the paper): in the plane x-z it is the paper's platform.
        """
        m_r, J_r, e_r, h_r = 6000.0, 196000.0, 5.0 / 6.0 * 1e-3, 5.0
        m_f, J_f, h_f = 18000.0, 59960.0, 0.4
        iy_r = J_r - m_r * h_r ** 2
        iy_f = J_f - m_f * (h_f / 2) ** 2
        slab = Body(m_f, (0.0, 0.0, h_f / 2),
                    _diag(iy_f, iy_f, 2 * iy_f - m_f * h_f ** 2 / 6))
        rotor = Rotor(Body(m_r, (0.0, 0.0, h_r), _diag(iy_r / 2, iy_r, iy_r / 2)),
                      (0.0, 1.0, 0.0), e_r, 0.0)
        return cls(slab, rotor)

    @classmethod
    def from_dict(cls, data, source: str = "<platform>") -> RigidPlatform:
        """A platform from the platform file's JSON object (docs/contracts.md)::

            {"foundation": {"mass", "centre_of_mass": [x, y, z], "inertia": 3x3},
             "rotor": {"mass", "position": [x, y, z], "axis": [ax, ay, 0],
                       "eccentricity", "inertia": 3x3, "polar_inertia" (default 0)}}

        SI units, positions from B.  Raises :class:`PlatformFileError` naming the key: an
        unknown or missing key, a value of the wrong shape or not finite, a mass or
        eccentricity not positive, an inertia not symmetric or not positive definite,
        an axis not a horizontal unit vector, a negative polar inertia.
        """
        spec = {"foundation": {"mass", "centre_of_mass", "inertia"},
                "rotor": {"mass", "position", "axis", "eccentricity", "inertia",
                          "polar_inertia"}}
        optional = {"rotor": {"polar_inertia"}}
        if not isinstance(data, dict):
            raise PlatformFileError(f"{source}: expected a JSON object with 'foundation' "
                                    "and 'rotor'")
        for key in data:
            if key not in spec:
                raise PlatformFileError(f"{source}: unknown key '{key}'; a platform file has "
                                        "'foundation' and 'rotor'")
        parts = {}
        for part, keys in spec.items():
            d = data.get(part)
            if not isinstance(d, dict):
                raise PlatformFileError(f"{source}: '{part}' is missing or not an object "
                                        f"(keys {', '.join(sorted(keys))})")
            for key in d:
                if key not in keys:
                    raise PlatformFileError(f"{source}: unknown key '{part}.{key}'; allowed "
                                            f"are {', '.join(sorted(keys))}")
            for key in keys - optional.get(part, set()):
                if key not in d:
                    raise PlatformFileError(f"{source}: '{part}.{key}' is missing")
            parts[part] = d
        f, r = parts["foundation"], parts["rotor"]

        def num(part, key, value, positive=True):
            name = f"{part}.{key}"
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not ok or not math.isfinite(value) or (value <= 0 if positive else value < 0):
                need = "a positive number" if positive else "a number >= 0"
                raise PlatformFileError(f"{source}: '{name}' = {value!r} must be {need}")
            return float(value)

        def vec(part, key, value):
            arr = _array(source, f"{part}.{key}", value, (3,))
            return tuple(arr.tolist())

        def inertia(part, value):
            name = f"{part}.inertia"
            arr = _array(source, name, value, (3, 3))
            if not np.allclose(arr, arr.T, rtol=1e-9, atol=1e-12 * np.abs(arr).max()):
                raise PlatformFileError(f"{source}: '{name}' is not symmetric")
            if np.linalg.eigvalsh(arr)[0] <= 0:
                raise PlatformFileError(f"{source}: '{name}' is not positive definite "
                                        f"(eigenvalues {np.linalg.eigvalsh(arr)})")
            return tuple(map(tuple, arr.tolist()))

        axis = np.asarray(vec("rotor", "axis", r["axis"]))
        if abs(np.linalg.norm(axis) - 1.0) > 1e-9 or abs(axis[2]) > 1e-9:
            raise PlatformFileError(f"{source}: 'rotor.axis' = {axis.tolist()} must be a "
                                    "horizontal unit vector ([ax, ay, 0], ax^2 + ay^2 = 1)")
        foundation = Body(num("foundation", "mass", f["mass"]),
                          vec("foundation", "centre_of_mass", f["centre_of_mass"]),
                          inertia("foundation", f["inertia"]))
        rotor = Rotor(Body(num("rotor", "mass", r["mass"]), vec("rotor", "position",
                                                                 r["position"]),
                           inertia("rotor", r["inertia"])), tuple(axis.tolist()),
                      num("rotor", "eccentricity", r["eccentricity"]),
                      num("rotor", "polar_inertia", r.get("polar_inertia", 0.0), False))
        return cls(foundation, rotor)

    def to_dict(self) -> dict:
        """The platform file's JSON object of this platform (:meth:`from_dict`'s inverse)."""
        f, r = self.foundation, self.rotor
        return {"foundation": {"mass": f.mass, "centre_of_mass": list(f.centre),
                               "inertia": [list(row) for row in f.inertia]},
                "rotor": {"mass": r.body.mass, "position": list(r.body.centre),
                          "axis": list(r.axis), "eccentricity": r.eccentricity,
                          "inertia": [list(row) for row in r.body.inertia],
                          "polar_inertia": r.polar_inertia}}

    @classmethod
    def from_file(cls, path) -> RigidPlatform:
        """:meth:`from_dict` of a JSON file."""
        path = str(path)
        try:
            with open(path, encoding="utf-8") as fh:
                data = json.load(fh)
        except FileNotFoundError:
            raise PlatformFileError(f"{path}: platform file not found") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise PlatformFileError(f"{path}: cannot read the platform file ({exc})") from None
        except json.JSONDecodeError as exc:
            raise PlatformFileError(f"{path}: not valid JSON ({exc.msg} at line "
                                    f"{exc.lineno})") from None
        return cls.from_dict(data, path)


#: the rotor's place of the six-DOF fit check: the paper's platform with its rotor moved
#: 1 m off the centre along x and its axis turned 30 degrees about z, so that the
#: unbalance loads every DOF (torsion through the offset, the y pair through the turn)
CHECK_ROTOR_POSITION = (1.0, 0.0, 5.0)
CHECK_ROTOR_AXIS = (-math.sin(math.radians(30.0)), math.cos(math.radians(30.0)), 0.0)


def check_platform() -> RigidPlatform:
    """The platform of a six-DOF fit's response check when none is given: the paper's
    (:meth:`RigidPlatform.paper`) with its rotor at :data:`CHECK_ROTOR_POSITION` and its
    axis along :data:`CHECK_ROTOR_AXIS`, so that every DOF responds."""
    return RigidPlatform.paper().with_rotor(CHECK_ROTOR_POSITION, CHECK_ROTOR_AXIS)


#: a six-DOF DOF of the soil model (rotations scaled by L) -> index in :data:`DOFS`
_MODEL_INDEX = {"ux": 0, "uy": 1, "uz": 2, "rxL": 3, "ryL": 4, "rzL": 5}


@dataclass(frozen=True)
class ScaledPlatform:
    """A :class:`RigidPlatform` on the soil model's DOFs ``ux, uy, uz, rxL, ryL, rzL``
    (rotations times the scaling length ``L`` [m]), with the interface of the planar
    :class:`ssi_kernel.platform.Platform` that the fit's response check uses.

    With ``S = diag(1, 1, 1, L, L, L)`` and ``q_s = S q`` the mass matrix is
    ``S^-1 M S^-1`` [kg] and the generalized forces ``S^-1 F`` [N] (moments / L).
    """

    platform: RigidPlatform
    L: float

    def _index(self, dofs):
        try:
            return [_MODEL_INDEX[d] for d in dofs]
        except KeyError as exc:
            raise PlatformFileError(f"a six-DOF platform has no DOF {exc.args[0]!r}; its "
                                    f"DOFs are {', '.join(_MODEL_INDEX)}") from None

    def _scale(self):
        return np.array([1.0, 1.0, 1.0, self.L, self.L, self.L])

    @functools.cached_property
    def _mass(self) -> np.ndarray:
        s = self._scale()
        return self.platform.mass_matrix() / np.outer(s, s)

    def mass_matrix(self, dofs=tuple(_MODEL_INDEX)) -> np.ndarray:
        """``S^-1 M S^-1`` on ``dofs`` [kg], shape (n, n)."""
        idx = self._index(dofs)
        return self._mass[np.ix_(idx, idx)].copy()

    def harmonic_force(self, omega, dofs=tuple(_MODEL_INDEX)) -> np.ndarray:
        """Complex amplitude of the steady unbalance at constant speed ``omega``
        [rad/s], shape (len(omega), n), ``f = Re(F^ e^{i psi})``: the force
        ``m_r e_r Omega^2 (e1 + i e_z)`` at the rotor's centre, its moment about B
        divided by L."""
        omega = np.atleast_1d(np.asarray(omega, float))
        rotor = self.platform.rotor
        gh, gv, _ = self._directions  # F = m_r e_r Omega^2 (e1 + i e_z), at the rotor
        gen = rotor.body.mass * rotor.eccentricity * (gh + 1j * gv)
        out = (omega ** 2)[:, None] * gen[None, :]
        return out[:, self._index(dofs)]

    @functools.cached_property
    def _directions(self):
        """``S^-1 [e1; r_R x e1]``, ``S^-1 [e_z; r_R x e_z]`` and ``S^-1 [0; a]``: the
        generalized force is linear in the planar ``f_u, f_w`` and in ``beta``."""
        rotor = self.platform.rotor
        r = np.asarray(rotor.body.centre, float)
        ez = np.array([0.0, 0.0, 1.0])
        s = self._scale()
        gh = np.concatenate([rotor.e1, np.cross(r, rotor.e1)]) / s
        gv = np.concatenate([ez, np.cross(r, ez)]) / s
        ga = np.concatenate([np.zeros(3), np.asarray(rotor.axis, float)]) / s
        return gh, gv, ga

    def forces_and_rates(self, t, profile, dofs=tuple(_MODEL_INDEX), left: bool = False):
        """The rotor's generalized force ``S^-1 [F; r_R x F - J_p beta a]`` [N] and its
        time derivative [N/s] at times ``t`` (shape (len(t), n) each), ``beta``
        piecewise constant (``left=True``: its left limit at the profile's breakpoints).

        ``F = f_u e1 + f_w e_z`` with the planar ``f_u, f_w`` of eq. 19-20 and their
        rates (:func:`ssi_kernel.platform.unbalance_forces`)."""
        from .platform import unbalance_forces

        t = np.asarray(t, dtype=float)
        w, b, psi = profile.at_segment(*profile.segment(t, left))
        rotor = self.platform.rotor
        fw, fu, _, dfw, dfu, _ = unbalance_forces(rotor.body.mass * rotor.eccentricity,
                                                   0.0, w, b, psi)
        gh, gv, ga = self._directions
        idx = self._index(dofs)
        gh, gv, ga = gh[idx], gv[idx], ga[idx]
        b = np.asarray(b, float)
        F = (np.multiply.outer(fu, gh) + np.multiply.outer(fw, gv)
             - rotor.polar_inertia * np.multiply.outer(b, ga))
        dF = np.multiply.outer(dfu, gh) + np.multiply.outer(dfw, gv)
        return F, dF

    def node(self, t: float, profile, idx, left: bool = False):
        """:meth:`forces_and_rates` at one time on the DOF indices ``idx`` (0..5), as
        lists (the stepper's fast path)."""
        from .platform import unbalance_forces

        w, b, psi = profile.scalar_state(t, left)
        rotor = self.platform.rotor
        fw, fu, _, dfw, dfu, _ = unbalance_forces(rotor.body.mass * rotor.eccentricity,
                                                   0.0, w, b, psi)
        gh, gv, ga = self._directions
        jb = rotor.polar_inertia * b
        return ([fu * gh[i] + fw * gv[i] - jb * ga[i] for i in idx],
                [dfu * gh[i] + dfw * gv[i] for i in idx])

    def forces(self, t, profile, dofs=tuple(_MODEL_INDEX)) -> np.ndarray:
        """The generalized rotor force [N] at times ``t``, shape (len(t), n)
        (:meth:`forces_and_rates`)."""
        return self.forces_and_rates(t, profile, dofs)[0]

    def unforced(self) -> ScaledPlatform:
        """The same platform with no unbalance and no spin (``e_r = J_p = 0``): the
        free motion, for the stability analysis."""
        rotor = dataclasses.replace(self.platform.rotor, eccentricity=0.0, polar_inertia=0.0)
        return ScaledPlatform(dataclasses.replace(self.platform, rotor=rotor), self.L)

    @property
    def unbalanced(self) -> bool:
        """Whether the rotor has an unbalance (``m_r e_r > 0``)."""
        return self.platform.rotor.eccentricity * self.platform.rotor.body.mass > 0

    @property
    def gyroscopic_inertia(self) -> float:
        """The rotor's polar inertia ``J_p`` [kg m^2] (0: no gyroscopic terms)."""
        return float(self.platform.rotor.polar_inertia)

    def gyroscopic(self, omega: float, dofs=tuple(_MODEL_INDEX)) -> np.ndarray:
        """``S^-1 G(omega) S^-1`` on ``dofs`` [kg/s], shape (n, n): the gyroscopic matrix
        (:meth:`Rotor.gyroscopic`) on the scaled DOFs."""
        idx = self._index(dofs)
        s = self._scale()
        G = self.platform.rotor.gyroscopic(omega) / np.outer(s, s)
        return G[np.ix_(idx, idx)]


#: the inertia components of a body as FMU parameters (symmetric: six of nine)
_INERTIA = (("xx", 0, 0), ("xy", 0, 1), ("xz", 0, 2), ("yy", 1, 1), ("yz", 1, 2),
            ("zz", 2, 2))


def _parameter_table():
    P = RigidPlatform.paper()
    f, r = P.foundation, P.rotor
    rows = [("m_f", f.mass, "kg", "foundation mass")]
    rows += [(f"c_f_{a}", f.centre[i], "m", f"foundation centre of mass, {a} from B")
             for i, a in enumerate("xyz")]
    rows += [(f"I_f_{k}", f.inertia[i][j], "kg.m2",
              f"foundation inertia about its centre of mass, {k}") for k, i, j in _INERTIA]
    rows += [("m_r", r.body.mass, "kg", "rotor mass")]
    rows += [(f"r_{a}", r.body.centre[i], "m", f"rotor centre, {a} from B")
             for i, a in enumerate("xyz")]
    rows += [("a_x", r.axis[0], "1", "rotor spin axis, x (horizontal unit vector)"),
             ("a_y", r.axis[1], "1", "rotor spin axis, y"),
             ("e_r", r.eccentricity, "m", "rotor eccentricity")]
    rows += [(f"I_r_{k}", r.body.inertia[i][j], "kg.m2",
              f"rotor inertia about its centre, {k}") for k, i, j in _INERTIA]
    rows += [("J_p", r.polar_inertia, "kg.m2",
              "rotor polar inertia about its axis (gyroscopic terms)")]
    return tuple(rows)


def parameters_of(platform: RigidPlatform) -> dict:
    """The six-DOF platform FMU's parameter values (:data:`PLATFORM6_PARAMETERS`) of a
    platform: name -> value."""
    f, r = platform.foundation, platform.rotor
    out = {"m_f": f.mass, "m_r": r.body.mass, "a_x": r.axis[0], "a_y": r.axis[1],
           "e_r": r.eccentricity, "J_p": r.polar_inertia}
    for i, a in enumerate("xyz"):
        out[f"c_f_{a}"] = f.centre[i]
        out[f"r_{a}"] = r.body.centre[i]
    for k, i, j in _INERTIA:
        out[f"I_f_{k}"] = f.inertia[i][j]
        out[f"I_r_{k}"] = r.body.inertia[i][j]
    return {k: float(out[k]) for k, *_ in PLATFORM6_PARAMETERS}


def platform_from_parameters(par: dict, source: str = "the platform FMU's parameters"
                             ) -> RigidPlatform:
    """The platform of the six-DOF platform FMU's parameters (checked as a platform file
    is: :meth:`RigidPlatform.from_dict`, the messages naming the file's keys)."""
    def inertia(p):
        M = [[0.0] * 3 for _ in range(3)]
        for k, i, j in _INERTIA:
            M[i][j] = M[j][i] = float(par[f"{p}_{k}"])
        return M
    data = {"foundation": {"mass": par["m_f"],
                           "centre_of_mass": [par[f"c_f_{a}"] for a in "xyz"],
                           "inertia": inertia("I_f")},
            "rotor": {"mass": par["m_r"], "position": [par[f"r_{a}"] for a in "xyz"],
                      "axis": [par["a_x"], par["a_y"], 0.0], "eccentricity": par["e_r"],
                      "inertia": inertia("I_r"), "polar_inertia": par["J_p"]}}
    return RigidPlatform.from_dict(data, source)


def _diag(a, b, c):
    return ((a, 0.0, 0.0), (0.0, b, 0.0), (0.0, 0.0, c))


def _array(source, name, value, shape):
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise PlatformFileError(f"{source}: '{name}' must be numbers of shape "
                                f"{shape}") from None
    if arr.shape != shape:
        raise PlatformFileError(f"{source}: '{name}' has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise PlatformFileError(f"{source}: '{name}' has a NaN or infinite entry")
    return arr


#: the six-DOF platform FMU's platform parameters: (name, default = the paper's platform,
#: unit, description); the profile's and the stepper's follow them
PLATFORM6_PARAMETERS = _parameter_table()


def _file_keys() -> dict:
    """Dotted key -> (part, field, index, unit) of every number a study can vary."""
    out = {}
    for part, vec, fields in (("foundation", "centre_of_mass", ("mass",)),
                              ("rotor", "position", ("mass", "eccentricity",
                                                     "polar_inertia"))):
        for f in fields:
            out[f"{part}.{f}"] = (part, f, None, {"mass": "kg", "eccentricity": "m",
                                                 "polar_inertia": "kg m^2"}[f])
        for i, a in enumerate("xyz"):
            out[f"{part}.{vec}.{a}"] = (part, vec, i, "m")
        for k, i, j in _INERTIA:
            out[f"{part}.inertia.{k}"] = (part, "inertia", (i, j), "kg m^2")
    out["rotor.axis_angle"] = ("rotor", "axis", "angle", "deg")
    return out


#: the platform file's numbers a parameter study varies (``cosim sweep --vary
#: rotor.position.x=0:2:5``): dotted keys of the file, ``.x .y .z`` for a vector's
#: components, ``.xx .xy ...`` for an inertia's (kept symmetric), and
#: ``rotor.axis_angle`` [deg], the axis ``a = (-sin theta, cos theta, 0)`` (0: along y,
#: the paper's; positive turns it about z, from y toward -x); key -> unit
PLATFORM_FILE_KEYS = {k: v[3] for k, v in _file_keys().items()}


def with_values(data: dict, values: dict) -> dict:
    """The platform file's object ``data`` with the numbers ``values`` (dotted key ->
    value, :data:`PLATFORM_FILE_KEYS`) put in; a copy, checked by
    :meth:`RigidPlatform.from_dict` where it is used.

    Raises
    ------
    PlatformFileError
        A key that is not one of :data:`PLATFORM_FILE_KEYS`.
    """
    import copy

    keys = _file_keys()
    out = copy.deepcopy(data)
    for key, value in values.items():
        if key not in keys:
            raise PlatformFileError(f"'{key}' is not a number of the platform file; the keys "
                                    f"are {', '.join(keys)}")
        part, name, index, _ = keys[key]
        d = out[part]
        if index is None:
            d[name] = float(value)
        elif index == "angle":
            th = math.radians(float(value))
            d[name] = [-math.sin(th), math.cos(th), 0.0]
        elif isinstance(index, tuple):
            i, j = index
            d[name][i][j] = d[name][j][i] = float(value)
        else:
            d[name][index] = float(value)
    return out
