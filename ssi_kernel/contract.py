"""The soil-model JSON contract: the only loader and validator (project and FMUs).

A soil model is the realized impedance in scaled SI units (``docs/contracts.md``)::

    K(s) = D0 + s D1 + C (s I - A)^-1 B,      x' = A x + B q,   f = D0 q + D1 q' + C x,

with ``q`` the generalized displacements [m], a subset of the planar ``w, u, phiL`` or of
the six DOFs ``ux, uy, uz, rxL, ryL, rzL`` in that order (rotations scaled: ``phiL = phi
L``, ``rxL = rx L``), and ``f`` the force the platform applies to the soil [N] (the
moments over L: ``f_phiL = M_y / L``).  The
JSON object has ``dofs``, ``A`` (nx x nx) [1/s], ``B`` (nx x n) [1/s], ``C`` (n x nx)
[N/m], ``D0`` (n x n) [N/m], ``D1`` (n x n) [N s/m] as nested lists, optionally
``scaling_length`` [m] (default 5), ``blocks`` (decoupled groups of DOFs and the ranges
of their states) and ``metadata`` (the fit's provenance, free form).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from .constants import DEFAULT_SCALING_LENGTH, DOF6_ORDER, DOF_ORDER, SCALED_ROTATIONS, dof_family
from .errors import SSIError

REQUIRED = ("dofs", "A", "B", "C", "D0", "D1")
MATRICES = ("A", "B", "C", "D0", "D1")


class ModelError(SSIError, ValueError):
    """A soil model that is malformed, inconsistent or unstable."""


@dataclass
class ModelData:
    """A validated soil model: the contract's fields as float arrays.

    Attributes
    ----------
    dofs : list of str
        DOFs, a non-empty subset of ``DOF_ORDER`` or ``DOF6_ORDER`` in that order (n of
        them).
    A, B, C, D0, D1 : ndarray
        Shapes (nx, nx), (nx, n), (n, nx), (n, n), (n, n); units in the module docstring.
    scaling_length : float
        L [m] of the rocking DOF ``phiL = phi L``.
    blocks : list of dict
        ``{"dofs": [...], "states": [start, stop]}``: decoupled groups covering every DOF
        and state exactly once (one block of everything if the JSON has none).
    metadata : dict
        Free-form provenance, passed through.
    """

    dofs: list
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D0: np.ndarray
    D1: np.ndarray
    scaling_length: float = DEFAULT_SCALING_LENGTH
    blocks: list = field(default_factory=list)
    metadata: dict = field(default_factory=dict)


def parse_model(data, source: str = "<model>", allow_unstable: bool = False) -> ModelData:
    """Validate a decoded soil-model JSON object.

    Parameters
    ----------
    data : object
        The decoded JSON (must be a dict with the fields of the contract).
    source : str
        Name of the input for the messages (a path).
    allow_unstable : bool
        Accept a model whose ``A`` has eigenvalues with non-negative real part.

    Returns
    -------
    ModelData

    Raises
    ------
    ModelError
        Naming the source, the field and what is expected.
    """
    if not isinstance(data, dict):
        raise ModelError(f"{source}: expected a JSON object with A, B, C, D0, D1, dofs")
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise ModelError(f"{source}: missing field(s) {missing} of the soil-model contract")
    dofs = data["dofs"]
    family = dof_family(dofs) if isinstance(dofs, list) and dofs else None
    if family is None or [d for d in family if d in dofs] != dofs:
        raise ModelError(f"{source}: 'dofs' = {dofs!r} must be a non-empty subset of "
                         f"{list(DOF_ORDER)} (planar) or of {list(DOF6_ORDER)} (six DOFs), "
                         "in that order")
    n = len(dofs)
    arrays = {}
    for key in MATRICES:
        try:
            arr = np.array(data[key], dtype=float)
        except (TypeError, ValueError):
            raise ModelError(f"{source}: '{key}' is not a numeric (nested) list") from None
        if arr.size and not np.all(np.isfinite(arr)):
            raise ModelError(f"{source}: '{key}' contains NaN or infinite entries")
        arrays[key] = arr
    nx = arrays["A"].shape[0] if arrays["A"].size else 0
    expect = {"A": (nx, nx), "B": (nx, n), "C": (n, nx), "D0": (n, n), "D1": (n, n)}
    for key, shape in expect.items():
        arr = arrays[key]
        if arr.size == 0 and 0 in shape:
            arrays[key] = np.zeros(shape)
        elif arr.shape != shape:
            raise ModelError(f"{source}: '{key}' has shape {arr.shape}, expected {shape} for "
                             f"{n} DOF(s) and {nx} internal state(s)")
    L = data.get("scaling_length", DEFAULT_SCALING_LENGTH)
    if not (isinstance(L, (int, float)) and math.isfinite(L) and L > 0):
        raise ModelError(f"{source}: scaling_length = {L!r} must be a positive number (m)")
    blocks = data.get("blocks") or [{"dofs": list(dofs), "states": [0, nx]}]
    check_blocks(blocks, dofs, nx, source)
    metadata = data.get("metadata") or {}
    if not isinstance(metadata, dict):
        raise ModelError(f"{source}: 'metadata' must be a JSON object")
    if nx and not allow_unstable:
        poles = np.linalg.eigvals(arrays["A"])
        bad = poles[poles.real >= 0]
        if bad.size:
            raise ModelError(
                f"{source}: the soil model is unstable: {len(bad)} eigenvalue(s) of A with "
                f"non-negative real part (largest {bad.real.max():.4g} 1/s). Refit it (vector "
                "fitting is stable by construction) or deflate it; allow it only if you know "
                "why.")
    return ModelData(list(dofs), arrays["A"], arrays["B"], arrays["C"], arrays["D0"],
                     arrays["D1"], float(L), [dict(b) for b in blocks], metadata)


def check_blocks(blocks, dofs, nx: int, source: str = "<model>") -> None:
    """Check that ``blocks`` cover ``dofs`` and the ``nx`` states with contiguous ranges.

    Raises
    ------
    ModelError
        Naming ``source`` and the offending entry.
    """
    seen, covered = [], 0
    for b in blocks:
        try:
            d, (s0, s1) = list(b["dofs"]), b["states"]
        except (KeyError, TypeError, ValueError):
            raise ModelError(f"{source}: malformed 'blocks' entry {b!r}") from None
        if s0 != covered or s1 < s0:
            raise ModelError(f"{source}: 'blocks' state ranges must be contiguous: {b!r}")
        covered = s1
        seen += d
    if sorted(seen) != sorted(dofs) or covered != nx:
        raise ModelError(f"{source}: 'blocks' do not cover dofs {list(dofs)} and {nx} states "
                         "exactly")


def read_model(path, allow_unstable: bool = False) -> ModelData:
    """Read and validate a soil-model JSON file.

    Parameters
    ----------
    path : str or Path
    allow_unstable : bool
        Accept an unstable ``A``.

    Returns
    -------
    ModelData

    Raises
    ------
    ModelError
        Missing or unreadable file, invalid JSON (with its line), or a violation of the
        contract (:func:`parse_model`).
    """
    path = str(path)
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise ModelError(f"{path}: soil model file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(f"{path}: cannot read the soil model ({exc})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    return parse_model(data, source=path, allow_unstable=allow_unstable)


def physical_matrices(data: ModelData):
    """The model in the physical ports (w, u [m], phi [rad]; forces N, N and N m).

    With ``phiL = L phi`` and ``f_phiL = M / L``, ``q = T q_p`` and ``f_p = T f`` for
    ``T = diag(1, .., L)`` (L on each scaled rotation), so
    ``K_p(s) = T K(s) T``: ``B_p = B T``, ``C_p = T C``, ``D0_p = T D0 T``, ``D1_p = T D1 T``
    (``A`` unchanged).

    Returns
    -------
    ports : list of str
        The port names (``constants.PORT_OF_DOF``), in the model's DOF order.
    A, B, C, D0, D1 : ndarray
    """
    from .constants import PORT_OF_DOF

    t = np.array([data.scaling_length if d in SCALED_ROTATIONS else 1.0 for d in data.dofs])
    return ([PORT_OF_DOF[d] for d in data.dofs], data.A.copy(), data.B * t[None, :],
            t[:, None] * data.C, t[:, None] * data.D0 * t[None, :],
            t[:, None] * data.D1 * t[None, :])
