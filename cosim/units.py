"""Units of the FMUs' variables (both backends): names and SI base-unit exponents.

The ports are physical: ``w, u`` [m] and ``phi`` [rad], with forces [N] on ``w, u`` and
the moment [N m] on ``phi``; six DOFs ``ux, uy, uz`` [m] and ``rx, ry, rz`` [rad], forces
and moments likewise.  A unit is built from its exponents of kg, m, s, rad
(:func:`si_unit`), named the way engineers write it (``N.s/m``, ``N.m/rad``,
``N/(m.s)``), and registered for the ``UnitDefinitions`` of the modelDescription.
"""

from __future__ import annotations

from ssi_kernel.rigid_platform import PLATFORM6_PARAMETERS

#: unit name -> base-unit exponents (kg, m, s, rad), filled by si_unit
BASE_UNITS: dict[str, dict[str, int]] = {}

_ORDER = ("kg", "m", "s", "rad")


def si_unit(kg: int = 0, m: int = 0, s: int = 0, rad: int = 0, name: str | None = None) -> str:
    """The unit with these base exponents; its name (``name``, or built: a force
    ``kg m s^-2`` is written ``N``, one more metre ``N.m``).

    Returns
    -------
    str
        The unit's name (registered in :data:`BASE_UNITS`).
    """
    exps = {"kg": kg, "m": m, "s": s, "rad": rad}
    if name is None:
        rest = dict(exps)
        num, den = [], []
        if rest["kg"] == 1:
            num.append("N")
            rest["kg"], rest["m"], rest["s"] = 0, rest["m"] - 1, rest["s"] + 2
            if rest["m"] >= 1:
                num.append("m")
                rest["m"] -= 1
        for b in _ORDER:
            e = rest[b]
            if e > 0:
                num.append(b if e == 1 else f"{b}{e}")
            elif e < 0:
                den.append(b if e == -1 else f"{b}{-e}")
        name = ".".join(num) or "1"
        if den:
            name += "/" + (den[0] if len(den) == 1 else "(" + ".".join(den) + ")")
    BASE_UNITS[name] = {k: v for k, v in exps.items() if v}
    return name


#: the rotational ports (rad; their force is a moment, N m): planar and six-DOF
ROTATION_PORTS = frozenset(("phi", "rx", "ry", "rz"))


def motion(port: str, rate: int = 0) -> dict:
    """Exponents of the ``rate``-th time derivative of a port's motion (m or rad)."""
    return {"rad": 1, "s": -rate} if port in ROTATION_PORTS else {"m": 1, "s": -rate}


def force(port: str, rate: int = 0) -> dict:
    """Exponents of the ``rate``-th time derivative of a port's force (N or N m)."""
    return {"kg": 1, "m": 2 if port in ROTATION_PORTS else 1, "s": -2 - rate}


def _combine(*parts, sign=(1, -1)) -> dict:
    out = {}
    for part, sg in zip(parts, sign):
        for k, v in part.items():
            out[k] = out.get(k, 0) + sg * v
    return out


def unit(exps: dict) -> str:
    return si_unit(**{k: exps.get(k, 0) for k in _ORDER})


def ratio(force_port: str, motion_port: str, time_power: int = 0) -> str:
    """Unit of d(force of force_port) / d(motion of motion_port) times s^time_power."""
    e = _combine(force(force_port), motion(motion_port))
    e["s"] = e.get("s", 0) + time_power
    return unit(e)


def interface_matrix_unit(ports, r: int, c: int) -> str:
    """Unit of ``SJ[r, c]`` (0-based): d pf_k (port i) / d (v, a, j)_l (port j),
    ``r = k n + i``, ``c = l n + j``: force/motion times s^(l + 1 - k)."""
    n = len(ports)
    k, i, lvl, j = r // n, r % n, c // n, c % n
    return ratio(ports[i], ports[j], lvl + 1 - k)


JOULE = si_unit(kg=1, m=2, s=-2, name="J")
WATT = si_unit(kg=1, m=2, s=-3, name="W")
SECOND = si_unit(s=1)
STATE = si_unit(m=1, s=1)  # the soil's internal states (the contract's m s)
PARAMETER_UNITS = {"m_r": si_unit(kg=1, name="kg"), "J_r": si_unit(kg=1, m=2, name="kg.m2"),
                   "e_r": si_unit(m=1), "h_r": si_unit(m=1), "m_f": si_unit(kg=1, name="kg"),
                   "J_f": si_unit(kg=1, m=2, name="kg.m2"), "h_f": si_unit(m=1),
                   "beta0": si_unit(rad=1, s=-2), "t_E": SECOND,
                   "omega0": si_unit(rad=1, s=-1), "t_hold": SECOND, "max_substep": SECOND}
#: the six-DOF platform's parameters (ssi_kernel.rigid_platform.PLATFORM6_PARAMETERS)
PARAMETER_UNITS.update({
    name: {"kg": si_unit(kg=1, name="kg"), "kg.m2": si_unit(kg=1, m=2, name="kg.m2"),
           "m": si_unit(m=1), "1": si_unit(name="1")}[u]
    for name, _v, u, _d in PLATFORM6_PARAMETERS if name not in PARAMETER_UNITS})


def _matrix_unit(base: str, idx: str, ports, stiffness: str, damping: str) -> str:
    """Unit of the entry ``idx`` (``"i,j]"``, 1-based) of a stiffness, damping or ``SJ``
    matrix variable ``base`` over the ports."""
    r, c = (int(x) - 1 for x in idx.rstrip("]").split(","))
    if base == "SJ":
        return interface_matrix_unit(ports, r, c)
    return ratio(ports[r], ports[c], 0 if base == stiffness else 1)


def soil_unit(name: str, ports) -> str | None:
    """Unit of a soil FMU variable (both backends) for the ports ``ports``."""
    ports = list(ports)
    base, _, idx = name.partition("[")
    if base in ports:
        return unit(motion(base))
    if base in ("D0", "D1", "SJ"):
        return _matrix_unit(base, idx, ports, "D0", "D1")
    if base in ("work", "work_memory"):
        return JOULE
    if base == "interface_step":
        return SECOND
    if base.startswith("der(x"):
        return si_unit(m=1)
    if base.startswith("der(work"):
        return WATT
    if base == "x":
        return STATE
    prefix, _, port = base.rpartition("_")
    return _port_rate_unit(prefix, port, {"v": 1, "a": 2, "j": 3},
                           {"f": 0, "m": 0, "dm": 1, "pf0": 0, "pf1": 1, "pf2": 2})


def _port_rate_unit(prefix: str, port: str, motion_rates: dict, force_rates: dict):
    """Unit of ``PREFIX_PORT``: the port's motion or force differentiated as often as the
    prefix says (``motion_rates`` / ``force_rates``: prefix -> number of time
    derivatives), or None for another prefix."""
    if prefix in motion_rates:
        return unit(motion(port, motion_rates[prefix]))
    if prefix in force_rates:
        return unit(force(port, force_rates[prefix]))
    return None


def rotor_unit(name: str, ports) -> str | None:
    """Unit of a rotor-platform FMU variable (both backends) for the ports ``ports``."""
    ports = list(ports)
    base, _, idx = name.partition("[")
    if base in PARAMETER_UNITS:
        return PARAMETER_UNITS[base]
    if base in ("K_if", "C_if", "SJ"):
        return _matrix_unit(base, idx, ports, "K_if", "C_if")
    if base == "omega_r":
        return si_unit(rad=1, s=-1)
    if base == "psi":
        return si_unit(rad=1)
    if base in ports:
        return unit(motion(base))
    if base.startswith("der("):
        inner = base[4:-1]
        if inner in ports:
            return unit(motion(inner, 1))
        return unit(motion(inner.partition("_")[2], 2))
    prefix, _, port = base.partition("_")
    if port not in ports:
        return None
    return _port_rate_unit(prefix, port, {"v": 1, "pv0": 1, "pv1": 2, "pv2": 3},
                           {"f": 0, "df": 1, "pf0": 0, "pf1": 1, "pf2": 2, "fr": 0})
