"""The realized soil impedance: ``K(s) = D0 + s D1 + C (s I - A)^-1 B``.

Time domain (scaled SI units, the contract of ``docs/contracts.md``): internal states
``x`` [m s] and

    x' = A x + B q,        f = D0 q + D1 q' + C x,

with ``q`` the generalized displacements in m, a subset of ``[w, u, phiL]`` or of the six
DOFs ``[ux, uy, uz, rxL, ryL, rzL]`` (rotations times L), and ``f`` the force the
platform applies to the soil, in N (moments over L: ``f_phiL = M_y / L``).  ``D0`` [N/m],
``D1`` [N s/m], ``C`` [N/m per state], ``B`` [1/s per m], ``A`` [1/s].

The paper's descriptor form (eq. 5, 22) with ``z = [q; x]`` is ``Ad z' - Bd z = [f; 0]``,

    Ad = [[D1, 0], [0, I]],     Bd = [[-D0, -C], [B, A]],

whose Schur complement on ``q`` gives back ``K(s)`` exactly.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ssi_kernel.constants import dof_family
from ssi_kernel.contract import ModelData, ModelError, parse_model, read_model

from .band import scaled_band
from .files import write_text_atomic

__all__ = ["ModelError", "SoilModel"]


@dataclass
class SoilModel:
    """State-space soil impedance in the JSON contract (see module docstring).

    ``blocks`` lists decoupled groups ``{"dofs": [...], "states": [start, stop]}`` (for
    example the vertical and the horizontal-rocking block); ``metadata`` carries the
    fit's provenance (method, order, errors, deflated eigenvalues, passivity margin).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D0: np.ndarray
    D1: np.ndarray
    dofs: list[str]
    scaling_length: float = 5.0
    blocks: list[dict] = field(default_factory=list)
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        self.A = np.atleast_2d(np.asarray(self.A, dtype=float))
        n = len(self.dofs)
        nx = self.A.shape[0] if self.A.size else 0
        self.A = self.A.reshape(nx, nx)
        self.B = np.asarray(self.B, dtype=float).reshape(nx, n)
        self.C = np.asarray(self.C, dtype=float).reshape(n, nx)
        self.D0 = np.asarray(self.D0, dtype=float).reshape(n, n)
        self.D1 = np.asarray(self.D1, dtype=float).reshape(n, n)
        self.dofs = list(self.dofs)
        if not self.blocks:
            self.blocks = [{"dofs": list(self.dofs), "states": [0, nx]}]

    # ------------------------------------------------------------------ basics
    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_dofs(self) -> int:
        return len(self.dofs)

    def poles(self) -> np.ndarray:
        """Eigenvalues of A [1/s] (the soil's own modes, platform held fixed)."""
        if self.n_states == 0:
            return np.zeros(0, dtype=complex)
        return np.linalg.eigvals(self.A)

    def max_real_pole(self) -> float:
        p = self.poles()
        return float(p.real.max()) if p.size else -math.inf

    def is_stable(self) -> bool:
        return self.max_real_pole() < 0.0

    def __call__(self, s) -> np.ndarray:
        """K(s) for complex ``s`` (scalar or array), shape ``(*s.shape, n, n)``."""
        s = np.asarray(s, dtype=complex)
        flat = s.reshape(-1)
        n, nx = self.n_dofs, self.n_states
        out = self.D0[None] + flat[:, None, None] * self.D1[None]
        if nx:
            lhs = flat[:, None, None] * np.eye(nx)[None] - self.A[None]
            rhs = np.broadcast_to(self.B, (len(flat), nx, n))
            out = out + self.C[None] @ np.linalg.solve(lhs, rhs)
        return out.reshape(s.shape + (n, n))

    def frequency_response(self, omega) -> np.ndarray:
        """K(i Omega), shape ``(nf, n, n)``."""
        return self(1j * np.asarray(omega, dtype=float))

    def static_stiffness(self) -> np.ndarray:
        """K(0) = D0 - C A^-1 B."""
        return self(np.array(0.0)).real

    def descriptor(self) -> tuple[np.ndarray, np.ndarray]:
        """The paper's form ``Ad z' - Bd z = [f; 0]``, ``z = [q; x]`` (eq. 5, 22)."""
        n, nx = self.n_dofs, self.n_states
        Ad = np.zeros((n + nx, n + nx))
        Bd = np.zeros((n + nx, n + nx))
        Ad[:n, :n] = self.D1
        Ad[n:, n:] = np.eye(nx)
        Bd[:n, :n] = -self.D0
        Bd[:n, n:] = -self.C
        Bd[n:, :n] = self.B
        Bd[n:, n:] = self.A
        return Ad, Bd

    def scaled_stiffness(self, alpha: float) -> SoilModel:
        """The model of a soil whose shear modulus is ``alpha`` times this one's, density
        and Poisson's ratio kept, exactly and without a refit.

        The wave speeds scale by ``sqrt(alpha)``, so ``K_alpha(s) = alpha K(s / sqrt(alpha))``:
        ``A -> sqrt(alpha) A``, ``B`` kept, ``C -> alpha sqrt(alpha) C``,
        ``D0 -> alpha D0``, ``D1 -> sqrt(alpha) D1``.

        Parameters
        ----------
        alpha : float
            Factor on the shear modulus (and Young's modulus), > 0.

        Returns
        -------
        SoilModel
        """
        if not (isinstance(alpha, (int, float)) and math.isfinite(alpha) and alpha > 0):
            raise ModelError(f"soil_stiffness = {alpha!r} must be a positive number")
        r = math.sqrt(alpha)
        meta = {**self.metadata, "soil_stiffness": float(alpha)}
        if "band" in meta:  # its frequencies scale by sqrt(alpha)
            meta["band"] = scaled_band(meta["band"], r)
        return SoilModel(r * self.A, self.B, alpha * r * self.C, alpha * self.D0,
                         r * self.D1, self.dofs, self.scaling_length,
                         [dict(b) for b in self.blocks], meta)

    # ------------------------------------------------------------------ structure
    def submodel(self, dofs) -> SoilModel:
        """The model restricted to ``dofs``, which must be a union of whole blocks."""
        order = dof_family(self.dofs)
        dofs = [d for d in order if d in dofs]
        if dofs == self.dofs:
            return self
        chosen = [b for b in self.blocks if set(b["dofs"]) & set(dofs)]
        got = sorted({d for b in chosen for d in b["dofs"]}, key=order.index)
        if got != dofs:
            raise ModelError(
                f"DOFs {dofs} cut through a coupled block of the soil model (blocks: "
                f"{[b['dofs'] for b in self.blocks]}); take whole blocks"
            )
        iq = [self.dofs.index(d) for d in dofs]
        ix = [i for b in chosen for i in range(b["states"][0], b["states"][1])]
        blocks, start = [], 0
        for b in chosen:
            size = b["states"][1] - b["states"][0]
            blocks.append({"dofs": list(b["dofs"]), "states": [start, start + size]})
            start += size
        return SoilModel(
            self.A[np.ix_(ix, ix)], self.B[np.ix_(ix, iq)], self.C[np.ix_(iq, ix)],
            self.D0[np.ix_(iq, iq)], self.D1[np.ix_(iq, iq)], dofs, self.scaling_length,
            blocks, dict(self.metadata),
        )

    @staticmethod
    def combine(models: list[SoilModel], metadata: dict | None = None) -> SoilModel:
        """Block-diagonal union of models with disjoint DOFs (e.g. vertical + rocking)."""
        order = dof_family([d for m in models for d in m.dofs])
        if order is None:
            raise ModelError("models to combine mix planar and six-DOF DOFs: "
                             f"{[m.dofs for m in models]}")
        models = sorted(models, key=lambda m: order.index(m.dofs[0]))
        dofs = [d for m in models for d in m.dofs]
        if len(set(dofs)) != len(dofs):
            raise ModelError(f"models to combine share DOFs: {dofs}")
        Ls = {m.scaling_length for m in models}
        if len(Ls) != 1:
            raise ModelError(f"models to combine have different scaling lengths {sorted(Ls)}")
        n, nx = len(dofs), sum(m.n_states for m in models)
        A, B, C = np.zeros((nx, nx)), np.zeros((nx, n)), np.zeros((n, nx))
        D0, D1 = np.zeros((n, n)), np.zeros((n, n))
        # the DOFs in their family's order (a six-DOF block such as {ux, ryL} is not
        # contiguous in it); the states block by block
        dofs = [d for d in order if d in dofs]
        blocks, ix = [], 0
        for m in models:
            b = m.n_states
            iq = [dofs.index(d) for d in m.dofs]
            A[ix:ix + b, ix:ix + b] = m.A
            B[ix:ix + b, iq] = m.B
            C[iq, ix:ix + b] = m.C
            D0[np.ix_(iq, iq)] = m.D0
            D1[np.ix_(iq, iq)] = m.D1
            for blk in m.blocks:
                blocks.append({"dofs": list(blk["dofs"]),
                               "states": [ix + blk["states"][0], ix + blk["states"][1]]})
            ix += b
        return SoilModel(A, B, C, D0, D1, dofs, Ls.pop(), blocks, metadata or {})

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict:
        return {
            "format": "ssi-cosim soil model 1",
            "dofs": list(self.dofs),
            "scaling_length": float(self.scaling_length),
            "units": {"q": "m", "f": "N", "A": "1/s", "B": "1/s", "C": "N/m",
                      "D0": "N/m", "D1": "N s/m"},
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "D0": self.D0.tolist(),
            "D1": self.D1.tolist(),
            "blocks": self.blocks,
            "metadata": _jsonable(self.metadata),
        }

    def to_json(self, path: str | Path | None = None) -> str:
        text = json.dumps(self.to_dict(), indent=1)
        if path is not None:
            write_text_atomic(path, text)
        return text

    @classmethod
    def from_data(cls, d: ModelData) -> SoilModel:
        """A model from the contract's validated fields
        (:func:`ssi_kernel.contract.parse_model`)."""
        return cls(d.A, d.B, d.C, d.D0, d.D1, d.dofs, d.scaling_length, d.blocks, d.metadata)

    @classmethod
    def from_dict(cls, data: dict, source: str = "<model>", allow_unstable: bool = False):
        """Build and validate a model from the JSON contract (clear errors, no NaN)."""
        return cls.from_data(parse_model(data, source, allow_unstable))

    @classmethod
    def from_json(cls, path: str | Path, allow_unstable: bool = False) -> SoilModel:
        """Read a model JSON file (the contract's loader,
        :func:`ssi_kernel.contract.read_model`)."""
        return cls.from_data(read_model(path, allow_unstable))


def _jsonable(obj):
    """Metadata to plain JSON types (complex -> [re, im], arrays -> lists)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (complex, np.complexfloating)):
        return [float(obj.real), float(obj.imag)]
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    return obj
