"""From an impedance table to a stable soil model: the chain of docs/theory.md, section 1.

    table (a0 or SI)  -> SI (Es, d, cs, zeta)  -> symmetrize hr/rh  -> scale (L)
      -> per decoupled block (vertical w; horizontal-rocking u, phiL):
           method "pade": Q^-1 P least squares (the paper), realization, deflation of
                          unstable modes (recorded), passivity check;
           method "vf":   vector fitting with common stable poles, the table's static
                          stiffness K(0) kept to 0.5 % per entry and its high-frequency
                          damping D1 within a factor 2 (soil_fmu.limits), passivity check
                          and enforcement by residue perturbation (the bounds kept);
      -> block-diagonal SoilModel with metadata (errors, limits, deflation, passivity).

The default weighting of vector fitting, ``relative``, judges every value of the table
relative to the local size of its entry (``sqrt(|K_ii| |K_jj|)`` at that frequency), so
the model is true at every frequency of the table, not only where one platform looks;
``response`` (an option) weights each frequency by the sensitivity of a given
platform's unbalance response, ``uniform`` each entry by its RMS.

Errors are reported like the paper's section 2 in dimensionless terms: the scaled
entries (all N/m) divided by ``Es d`` when the table came with Es and d, otherwise in N/m.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ssi_kernel.constants import DOF6_ORDER, PORT_OF_DOF

from .band import fitted_band
from .deflation import DeflationError, deflate
from .limits import DASHPOT_FACTOR, STATIC_TOLERANCE, bounds, dashpot_limit, static_limit
from .matrix_table import MatrixTable, model_dof
from .model import SoilModel
from .pade import FitError, fit_pade, minimum_samples
from .passivity import check_passivity, enforce_passivity, passivity_problem
from .response import peak_deviations
from .tables import ImpedanceTable
from .vectfit import extend_orders, fit_vector, fit_weights, local_scale

METHODS = ("pade", "vf")
#: the paper's orders: M = 7, except M = 8 for the vertical half-space case (section 7)
PAPER_ORDER = 7

ENTRY_NAMES = {("w", "w"): "zz", ("u", "u"): "hh", ("u", "phiL"): "u_phiL",
               ("phiL", "u"): "phiL_u", ("phiL", "phiL"): "phiL_phiL"}


#: the rotor's top speed [rad/s] of the paper's run-up: the response check reports the
#: peaks up to it apart from those over the whole band
PAPER_OPERATING_SPEED = 180.0


@dataclass
class FitOptions:
    """Options of :func:`fit_table`; the defaults are those of ``cosim fit``."""

    method: str = "vf"
    order: int | str | dict = "auto"  # int or "auto" for all blocks, or {"w": M, "u": M}
    scaling_length: float = 5.0
    symmetrize: bool = True
    deflate: bool = True
    enforce_passivity: bool = True
    allow_unstable: bool = False
    refit_after_deflation: bool = False
    vf_iterations: int = 40
    tolerance: float = 0.005  # order "auto": the fit's measure to reach
    response_tolerance: float = 0.01  # response weighting: largest deviation of the peaks
    max_order: int = 20  # order "auto": the highest order tried
    weighting: str = "relative"  # vf: "relative", "response" (for the platform) or "uniform"
    limits: bool = True  # vf: K(0) and D1 kept near the table's (soil_fmu.limits.bounds)
    platform: object = None  # ssi_kernel.platform.Platform of the response check/weighting
    operating_speed: float | None = PAPER_OPERATING_SPEED  # rad/s, the response check
    progress: bool = False  # order "auto": a progress bar per block (tqdm, on stderr)
    #: [Hz]: hold the table's low-frequency loss factor from this frequency up by
    #: relaxation terms (soil_fmu.relaxation); None: keep K(0), give the damping up below
    keep_damping_from: float | None = None

    def response_platform(self, six_dof: bool = False):
        """The platform of the response check and weighting, on the model's scaled DOFs.

        Planar: the given :class:`ssi_kernel.platform.Platform`, or the paper's with this
        fit's L.  Six DOFs (``six_dof``): the given
        :class:`ssi_kernel.rigid_platform.RigidPlatform`, or
        :func:`ssi_kernel.rigid_platform.check_platform` (the paper's with its rotor off
        the centre and its axis turned, so that every DOF responds), scaled by L."""
        from ssi_kernel.platform import Platform
        from ssi_kernel.rigid_platform import RigidPlatform, check_platform

        if six_dof:
            mine = self.platform if isinstance(self.platform, RigidPlatform) else None
            return (mine or check_platform()).scaled(self.scaling_length)
        if isinstance(self.platform, RigidPlatform):
            raise FitError("a platform file describes a six-DOF platform; a planar fit's "
                           "response check takes the planar platform's flags")
        return self.platform if self.platform is not None else Platform(L=self.scaling_length)

    def order_for(self, dofs):
        """The order of the block ``dofs``: an int, or ``"auto"`` (a dict names a block
        by any of its DOFs, a six-DOF rotation also by its port name, ``rx`` for
        ``rxL``)."""
        if isinstance(self.order, dict):
            for d in dofs:
                for key in (d, PORT_OF_DOF.get(d), _PLANAR_ORDER_KEY.get(d)):
                    if key in self.order:
                        return _order_value(self.order[key])
            raise FitError(f"no order given for block {dofs} in {self.order}")
        return _order_value(self.order)


#: a six-DOF block without an order of its own takes the planar one: uz the vertical
#: order, the sway-rocking pairs and torsion the horizontal one
_PLANAR_ORDER_KEY = {"uz": "w", "ux": "u", "uy": "u", "rxL": "phiL", "ryL": "phiL",
                     "rzL": "u"}


def _order_value(order):
    if order == "auto":
        return "auto"
    return int(order)


@dataclass
class BlockFit:
    dofs: list[str]
    method: str
    order: int
    omega: np.ndarray
    K_data: np.ndarray
    model: SoilModel
    errors: dict
    errors_before_deflation: dict | None = None
    errors_after_deflation: dict | None = None  # before the optional refit
    deflated: list = field(default_factory=list)  # [(original, shifted), ...]
    passivity: dict | None = None
    passivity_before: dict | None = None
    notes: list[str] = field(default_factory=list)
    condition: float | None = None
    measure: float | None = None  # the fit's own error measure (order "auto")
    causality: dict | None = None  # vf: the same order with unstable poles allowed
    uniform_error: float | None = None  # vf: worst error of the uniformly weighted fit
    response_deviation: float | None = None  # vf: largest deviation of the response peaks
    limits: dict | None = None  # K(0) and D1: the table's, the model's, how (fit_limits)
    relaxation: dict | None = None  # keep_damping_from: its loss and drift (_fit_with_relaxation)


@dataclass
class FitResult:
    model: SoilModel
    blocks: list[BlockFit]
    error_unit: tuple[float, str]
    table: ImpedanceTable
    options: FitOptions
    conversion: dict | None = None  # es [Pa], diameter [m], cs [m/s] of a0 tables
    _response: dict | None = field(default=None, repr=False)
    _family: list | None = field(default=None, repr=False)

    def family_check(self) -> list | None:
        """The response check over the family of platforms (:mod:`soil_fmu.family`: the
        platform of the options with its masses and inertias x 1/4 .. 4), per block of a
        planar model; None for a six-DOF one (its check platform alone).  Computed once."""
        if self.six_dof:
            return None
        if self._family is None:
            from .family import family_check

            self._family = family_check(
                [(b.omega, b.K_data, b.model, b.dofs) for b in self.blocks],
                self.options.response_platform())
        return self._family

    def response_check(self) -> dict:
        """The platform's steady-state unbalance response from the table against the
        model's, per DOF (:func:`soil_fmu.response.response_check`, peaks refined, over
        the band and the operating range), for the platform of the options (the paper's by
        default); computed once."""
        if self._response is None:
            from .response import response_check

            six = self.six_dof
            platform = self.options.response_platform(six)
            out = {}
            if six:  # the mass and the rotor couple the blocks: the whole model at once
                dofs = list(self.model.dofs)
                omega = self.blocks[0].omega
                K = np.zeros((len(omega), len(dofs), len(dofs)), complex)
                for b in self.blocks:
                    idx = [dofs.index(d) for d in b.dofs]
                    K[np.ix_(range(len(omega)), idx, idx)] = b.K_data
                out = response_check(omega, K, self.model, dofs, platform,
                                     self.options.operating_speed)
            else:
                for b in self.blocks:
                    out.update(response_check(b.omega, b.K_data, b.model, b.dofs, platform,
                                              self.options.operating_speed))
            self._response = out
        return self._response

    @property
    def six_dof(self) -> bool:
        """Whether the model's DOFs are the six-DOF family (``ux ... rzL``)."""
        return self.model.dofs[0] in DOF6_ORDER


def component_errors(K_data: np.ndarray, K_model: np.ndarray, dofs, unit: float) -> dict:
    """Per entry: max absolute and discrete L2 error of real and imaginary part.

    ``eps_abs = max_j |e_j|``, ``eps_L2 = sqrt(sum_j e_j^2)`` (the paper's measures, in the
    dimensionless unit ``K / unit``), the relative RMS error
    ``sqrt(sum |K_model - K_data|^2 / sum |K_data|^2)`` (for an entry that is zero in
    the data, relative to the mean square of the block's entries), and the *local*
    relative error ``|K_model - K_data| / sqrt(|K_ii| |K_jj|)`` at each frequency
    (:func:`soil_fmu.vectfit.local_scale`; for a diagonal entry its own relative error),
    its RMS ``local_rms`` and maximum ``local_max`` over the frequencies.
    """
    out = {}
    block_ms = float(np.mean(np.sum(np.abs(K_data) ** 2, axis=0)))  # mean over entries
    scale = local_scale(K_data, [(i, j) for i in range(len(dofs)) for j in range(len(dofs))])
    for i, a in enumerate(dofs):
        for j, b in enumerate(dofs):
            name = entry_name(a, b)
            e = (K_model[:, i, j] - K_data[:, i, j]) / unit
            d = K_data[:, i, j]
            denom = float(np.sum(np.abs(d) ** 2))
            if denom <= 1e-20 * block_ms:  # an entry that is zero: relative to the block
                denom = block_ms
            local = np.abs(e * unit) / np.maximum(scale[:, i * len(dofs) + j], 1e-300)
            out[name] = {
                "re_max_abs": float(np.abs(e.real).max()),
                "re_l2": float(np.sqrt(np.sum(e.real ** 2))),
                "im_max_abs": float(np.abs(e.imag).max()),
                "im_l2": float(np.sqrt(np.sum(e.imag ** 2))),
                "rel_rms": float(np.sqrt(np.sum(np.abs(e * unit) ** 2) / denom)),
                "local_rms": float(np.sqrt(np.mean(local ** 2))),
                "local_max": float(local.max()),
            }
    return out


def refit_output(model: SoilModel, omega, K) -> SoilModel:
    """Least-squares refit of ``C, D0, D1`` with ``A, B`` fixed.

    ``K(i Omega_j) = D0 + i Omega_j D1 + C X_j``, ``X_j = (i Omega_j I - A)^-1 B``, is
    linear in the unknowns; each row of K is a separate real least-squares problem.
    """
    omega = np.asarray(omega, dtype=float)
    nf, n, _ = K.shape
    N = model.n_states
    s = 1j * omega
    X = np.linalg.solve(s[:, None, None] * np.eye(N)[None] - model.A[None],
                        np.broadcast_to(model.B, (nf, N, n)))  # (nf, N, n)
    design = np.zeros((nf, n, N + 2 * n), complex)
    design[:, :, :N] = np.transpose(X, (0, 2, 1))
    for j in range(n):
        design[:, j, N + j] = 1.0
        design[:, j, N + n + j] = s
    D = design.reshape(nf * n, -1)
    Dr = np.vstack([D.real, D.imag])
    cn = np.linalg.norm(Dr, axis=0)
    cn[cn == 0] = 1.0
    C, D0, D1 = np.zeros((n, N)), np.zeros((n, n)), np.zeros((n, n))
    for i in range(n):
        y = K[:, i, :].reshape(-1)
        c = np.linalg.lstsq(Dr / cn, np.concatenate([y.real, y.imag]), rcond=None)[0] / cn
        C[i], D0[i], D1[i] = c[:N], c[N:N + n], c[N + n:]
    return SoilModel(model.A, model.B, C, D0, D1, model.dofs, model.scaling_length,
                     metadata=dict(model.metadata))


def entry_name(row: str, col: str) -> str:
    """The name of a model entry in the fit's errors and reports: ``zz``, ``hh``,
    ``u_phiL`` ... for the planar DOFs, ``<row>_<col>`` (``ux_ryL``) for six DOFs."""
    return ENTRY_NAMES.get((row, col), f"{row}_{col}")


def split_blocks(dofs) -> list[list[str]]:
    """Decoupled blocks of eq. (6)/(10): vertical alone, horizontal with rocking."""
    blocks = []
    if "w" in dofs:
        blocks.append(["w"])
    hr = [d for d in ("u", "phiL") if d in dofs]
    if hr:
        blocks.append(hr)
    return blocks


def _fit_block(omega, Kb, dofs, opts: FitOptions, unit: float) -> BlockFit:
    M = opts.order_for(dofs)
    if M == "auto":
        return _auto_order(omega, Kb, dofs, opts, unit)
    if M < 0:
        raise FitError(f"order M = {M} for block {dofs} must be >= 0")
    L = opts.scaling_length
    if opts.method == "pade":
        fit = fit_pade(omega, Kb, M)
        model = fit.to_model(dofs, L)
        errs = component_errors(Kb, model.frequency_response(omega), dofs, unit)
        blk = BlockFit(dofs, "pade", M, omega, Kb, model, errs, condition=fit.condition)
        if fit.rank_deficiency:
            blk.notes.append(f"least-squares problem rank deficient by {fit.rank_deficiency} "
                             "(order higher than the data support); minimum-norm solution")
        if not model.is_stable() and opts.deflate:
            try:
                res = deflate(model.A)
            except DeflationError as exc:
                if not opts.allow_unstable:
                    raise FitError(f"block {dofs}, order {M}: {exc}") from None
                blk.notes.append(f"deflation failed, model kept UNSTABLE: {exc}")
            else:
                blk.errors_before_deflation = errs
                model = SoilModel(res.A, model.B, model.C, model.D0, model.D1, dofs, L)
                blk.model = model
                blk.deflated = list(zip(res.original, res.shifted))
                blk.errors = component_errors(Kb, model.frequency_response(omega), dofs, unit)
                if opts.refit_after_deflation:
                    model = refit_output(model, omega, Kb)
                    blk.model = model
                    blk.errors_after_deflation = blk.errors
                    blk.errors = component_errors(Kb, model.frequency_response(omega), dofs,
                                                  unit)
                    blk.notes.append("C, D0, D1 refitted by least squares after deflation "
                                     "(A, hence poles and eigenvectors, kept)")
        if not model.is_stable() and not opts.allow_unstable:
            bad = [p for p in model.poles() if p.real >= 0]
            raise FitError(
                f"block {dofs}: the order-{M} Q^-1 P fit has {len(bad)} unstable mode(s) "
                f"(max Re {max(p.real for p in bad):.4g} 1/s) and deflation is off; enable "
                "deflation, change `order`, use `method=vf`, or pass `allow_unstable`")
        blk.passivity = check_passivity(model, omega).to_dict() if model.is_stable() else None
        blk.measure = worst_error(blk.errors)
        return blk
    if opts.method == "vf":
        return _vf_block(omega, Kb, dofs, M, opts, unit)
    raise FitError(f"unknown method {opts.method!r}; choose one of {', '.join(METHODS)}")


WEIGHTINGS = ("relative", "response", "uniform")


def response_weight(omega, Kb, dofs, platform, floor: float = 0.1) -> np.ndarray | None:
    """Weight per data frequency: how much an error of the block's K there changes the
    platform's steady-state unbalance response.

    With the dynamic stiffness ``D = K(i Omega) - Omega^2 J`` (J the platform's inertia on
    the block's DOFs) the response is ``x = D^-1 F(Omega)`` (F the unbalance force) and an
    error ``dK`` changes it by ``dx = -D^-1 dK x``, so ``|dx| <= ||D^-1|| |x| |dK|``: the
    weight is ``||D^-1||_2 |x|``, scaled to RMS 1 and floored at ``floor`` so that no
    frequency is given up (without the floor the fits of the cone tables, whose coupling
    is zero, drift far from the data away from the resonances; 0.1 measured best on the
    built-in tables, 2026-12-16).  None if the rotor does not load the block (no
    unbalance, or a singular D).

    Parameters
    ----------
    omega : ndarray, shape (nf,)
        Frequencies [rad/s].
    Kb : ndarray, shape (nf, n, n)
        The block's data [N/m] (scaled DOFs).
    dofs : list of str
    platform : ssi_kernel.platform.Platform
    floor : float
        Smallest weight relative to the RMS weight.

    Returns
    -------
    ndarray, shape (nf,), or None
    """
    J = platform.mass_matrix(dofs)
    F = platform.harmonic_force(omega, dofs)
    w = np.zeros(len(omega))
    for k, W in enumerate(omega):
        D = Kb[k] - W ** 2 * J
        try:
            Di = np.linalg.inv(D)
        except np.linalg.LinAlgError:
            return None
        w[k] = np.linalg.norm(Di, 2) * np.linalg.norm(Di @ F[k])
    if not (np.all(np.isfinite(w)) and w.max() > 0):
        return None
    return np.maximum(w / np.sqrt(np.mean(w ** 2)), floor)


def worst_error(errors: dict, key: str = "rel_rms") -> float:
    """The worst error ``key`` (``rel_rms``, ``local_rms`` or ``local_max``, see
    :func:`component_errors`) over a block's entries."""
    return max(e[key] for e in errors.values())


@dataclass
class _Weighting:
    """How one chain of vector fits weights the block: ``name`` (a :data:`WEIGHTINGS`
    entry), the per-frequency weight ``fw`` (response sensitivity, or None) and the
    vectfit keywords."""

    name: str
    fw: np.ndarray | None

    @property
    def entries(self) -> str:
        return "relative" if self.name == "relative" else "rms"

    def weights(self, Kb) -> np.ndarray:
        """The fit's weights (nf, n, n) of every entry and frequency (its own norm)."""
        nf, n, _ = Kb.shape
        entries = [(i, j) for i in range(n) for j in range(n)]
        F = np.stack([Kb[:, i, j] for (i, j) in entries], axis=1)
        scale = local_scale(Kb, entries) if self.entries == "relative" else None
        return fit_weights(F, self.fw, scale=scale).reshape(nf, n, n)


class _Chains:
    """The nested vector fits (:func:`soil_fmu.vectfit.fit_vector_orders`) of a block in
    each of ``weightings``, extended order by order as they are asked for:
    ``chains.upto(M)`` -> ``{name: fit of order M}``; with ``limits``
    (:func:`fit_limits`) K(0) and D1 kept within their bounds."""

    def __init__(self, omega, Kb, opts: FitOptions, weightings, limits, callback=None):
        self.omega, self.Kb, self.opts = omega, Kb, opts
        self.weightings, self.callback = weightings, callback
        self.bounds = limits["bounds"] if limits else None
        self.fits = {wt.name: [] for wt in weightings}  # [m - 1]: order m
        self.zero = {}

    def upto(self, M: int) -> dict:
        out = {}
        for wt in self.weightings:
            kw = dict(frequency_weight=wt.fw, weighting=wt.entries, bounds=self.bounds)
            if M == 0:
                if wt.name not in self.zero:
                    self.zero[wt.name] = fit_vector(self.omega, self.Kb, 0, **kw)
                out[wt.name] = self.zero[wt.name]
                continue
            fits = extend_orders(self.omega, self.Kb, self.fits[wt.name], M, self.callback,
                                 iterations=self.opts.vf_iterations, **kw)
            out[wt.name] = fits[M - 1]
        return out


def _vf_weightings(omega, Kb, dofs, opts: FitOptions) -> list[_Weighting]:
    """The weightings whose fits are candidates: the one asked for, and with response
    weighting also the uniform one (a fallback where the response-weighted fit is not
    passive or worse)."""
    if opts.weighting not in WEIGHTINGS:
        raise FitError(f"unknown weighting {opts.weighting!r}; choose one of "
                       f"{', '.join(WEIGHTINGS)}")
    if opts.weighting != "response":
        return [_Weighting(opts.weighting, None)]
    fw = response_weight(omega, Kb, dofs, opts.response_platform())
    if fw is None:  # the rotor does not load this block
        return [_Weighting("uniform", None)]
    return [_Weighting("response", fw), _Weighting("uniform", None)]


def fit_limits(omega, Kb) -> dict:
    """The limits of the block's table a vector fit keeps: ``{"static": Limit,
    "dashpot": Limit, "bounds": ...}`` (:mod:`soil_fmu.limits`), or None if they are not
    a valid target (a static stiffness that is not positive definite cannot belong to a
    passive model; the fit then leaves K(0) free and its report says so)."""
    static, dashpot = static_limit(omega, Kb), dashpot_limit(omega, Kb)
    K0 = static.value
    if np.linalg.eigvalsh(0.5 * (K0 + K0.T))[0] <= 0:
        return None
    return {"static": static, "dashpot": dashpot, "bounds": bounds(static, dashpot)}


def _vf_block(omega, Kb, dofs, M, opts: FitOptions, unit: float, chains=None,
              weightings=None, limits=None) -> BlockFit:
    """The vector fit of one block at order M, passive if it can be made so.

    Candidates — the nested vector fit (:class:`_Chains`) in each weighting; of a fit
    that is not passive also the two best fits from its other starts — each made passive
    (residue perturbation in the fit's own norm, the limits kept); kept is a passive one
    before a non-passive one, then (response weighting) one whose platform response peaks
    are within ``opts.response_tolerance`` of the table's, then the smallest measure
    (:func:`_measure`).
    """
    L = opts.scaling_length
    if chains is None:
        weightings = _vf_weightings(omega, Kb, dofs, opts)
        limits = fit_limits(omega, Kb) if opts.limits else None
        chains = _Chains(omega, Kb, opts, weightings, limits)
    by_name = {w.name: w for w in weightings}
    pool = []  # (weighting, fit, report): the best fit, and if it is not passive the
    for label, fit in chains.upto(M).items():  # two best of the other starts' fits too
        pool.append((label, fit, check_passivity(fit, omega)))
        if not pool[-1][2].passive:
            for alt in sorted(fit.alternatives, key=lambda f: f.weighted_error)[:2]:
                pool.append((label, alt, check_passivity(alt, omega)))
    by_response = opts.weighting == "response"
    platform = opts.response_platform() if by_response else None
    asked = weightings[0]
    candidates = []
    for label, vf, rep in pool:
        before = rep.to_dict()
        notes = []
        wt = by_name[label]
        if (not rep.passive or passivity_problem(vf.to_model(dofs, L)) is not None) \
                and opts.enforce_passivity:
            vf, rep = enforce_passivity(vf, omega, Kb, weights=wt.weights(Kb),
                                        bounds=limits["bounds"] if limits else None)
            notes.append("passivity enforced by residue perturbation"
                         + (" (K(0) and D1 kept in their bounds)" if limits else "")
                         + ("" if rep.passive else " (NOT fully achieved)"))
        model = vf.to_model(dofs, L)
        passive = rep.passive and passivity_problem(model) is None
        rep.passive = passive
        Km = model.frequency_response(omega)
        errs = component_errors(Kb, Km, dofs, unit)
        how = []
        if label == "response":
            how.append("weighted by the response sensitivity of the platform (||D^-1|| |x|, "
                       "D = K - Omega^2 J): --weighting response")
        elif label == "relative":
            how.append("weighted relative to the local size of each entry "
                       "(sqrt(|K_ii| |K_jj|) at each frequency)")
        elif asked.name == "response":
            how.append("weighted uniformly: the response-weighted fit was worse by the "
                       "response measure, or not passive")
        if M > 0:
            start = vf.history[-1].get("start", "?") if vf.history else "?"
            how.append(f"poles from the {start} start"
                       + (", refined by variable projection"
                          if any(h["iteration"] == "refined" for h in vf.history) else ""))
        peaks = (peak_deviation(omega, Kb, model, dofs, platform) if by_response
                 else float("nan"))
        candidates.append(_Candidate(label, rep, before, how + notes, model, errs,
                                     _measure(Km, Kb, asked, errs), peaks))
    several = len(candidates) > 1
    best = min(candidates, key=lambda c: (
        not c.report.passive,
        by_response and several and not c.peaks <= opts.response_tolerance, c.measure))
    uniform = [c for c in candidates if c.label == "uniform"]
    passive = [c for c in uniform if c.report.passive]
    blk = BlockFit(dofs, "vf", M, omega, Kb, best.model, best.errors,
                   passivity=best.report.to_dict(), passivity_before=best.before,
                   notes=best.notes, measure=best.measure,
                   uniform_error=(min(worst_error(c.errors) for c in (passive or uniform))
                                  if uniform else None),
                   response_deviation=best.peaks if by_response else None)
    blk.limits = _limits_meta(limits, best.model, omega, Kb)
    return blk


def _limits_meta(limits, model, omega, Kb) -> dict:
    """K(0) and D1 of the model against the table's (:mod:`soil_fmu.limits`), per entry
    (relative deviation), and how the table's were obtained; without honoured limits the
    table's are still computed, for the report."""
    honoured = limits is not None
    limits = limits or {"static": static_limit(omega, Kb), "dashpot": dashpot_limit(omega, Kb)}
    out = {"honoured": honoured, "static_tolerance": STATIC_TOLERANCE,
           "dashpot_factor": DASHPOT_FACTOR}
    for key, mine in (("static", model.static_stiffness()), ("dashpot", model.D1)):
        ref = limits[key].value
        diag = np.sqrt(np.outer(np.abs(np.diag(ref)), np.abs(np.diag(ref))))
        # each entry against its own size (a coupling term: at least 1 % of sqrt(K_ii K_jj))
        own = np.maximum(np.abs(ref), np.where(np.eye(len(ref), dtype=bool), 0.0, 0.01 * diag))
        dev = (np.asarray(mine) - ref) / np.where(own > 0, own, 1.0)
        out[key] = {"table": ref.tolist(), "model": np.asarray(mine).tolist(),
                    "deviation": dev.tolist(), "how": limits[key].how,
                    "worst": float(np.abs(dev).max())}
        tol = limits[key].tolerance
        if tol is not None:  # the table's value's uncertainty, relative to the entry
            out[key]["uncertainty"] = (np.asarray(tol) / np.where(own > 0, own, 1.0)).tolist()
    return out


@dataclass
class _Candidate:
    """One candidate fit of :func:`_vf_block`."""

    label: str  # its weighting
    report: object  # PassivityReport
    before: dict  # the passivity report before enforcement
    notes: list
    model: SoilModel
    errors: dict
    measure: float  # the fit's own measure (_measure)
    peaks: float  # the largest deviation of the response peaks (peak_deviation)


def _measure(Km, Kb, wt: _Weighting, errors) -> float:
    """The fit's own measure of the weighting asked for: the worst over the entries of
    the RMS local relative error (relative), of the relative RMS error weighted by the
    response sensitivity (response), or of the relative RMS error (uniform)."""
    if wt.name == "relative":
        return worst_error(errors, "local_rms")
    if wt.fw is None:
        return worst_error(errors)
    w2 = wt.fw[:, None, None] ** 2
    num = np.sum(np.abs(Km - Kb) ** 2 * w2, axis=0)
    den = np.sum(np.abs(Kb) ** 2 * w2, axis=0)
    zero = den <= 1e-20 * den.mean()  # an entry that is zero: relative to the block
    den = np.where(zero, den.mean(), den)
    return float(np.sqrt(num / den).max())


def peak_deviation(omega, Kb, model, dofs, platform) -> float:
    """The largest deviation of the platform's response peaks from the model against
    those straight from the block's table (:func:`soil_fmu.response.peak_deviations`;
    0 if the rotor does not load the block)."""
    dev = peak_deviations(omega, Kb, model, dofs, platform)
    return max((abs(v) for v in dev.values()), default=0.0)


#: order "auto" without an order that reaches the tolerance: the smallest order whose
#: error is within this factor of the smallest error reached
AUTO_KNEE = 1.1
#: order "auto" stops after this many orders in a row that did not bring the error below
#: 1 / AUTO_KNEE of the best so far (a plateau: the next orders are no better than it)
AUTO_PLATEAU = 6
#: order "auto" past the tolerance: an order counts as a gain if it divides the error by
#: at least this factor (a table made from a rational model falls to round-off at its
#: true order) ...
AUTO_GAIN = 2.0
#: ... and the search ends after this many orders in a row without a gain; below this
#: error (round-off of the fit's least squares) no order gains anything
AUTO_PAST = 2
AUTO_ROUNDOFF = 1e-10


def _measure_name(opts: FitOptions) -> str:
    if opts.method == "vf" and opts.weighting == "response":
        return "worst relative RMS error over the entries, weighted by the response sensitivity"
    if opts.method == "vf" and opts.weighting == "relative":
        return ("worst RMS over the frequencies of the local relative error, over the "
                "entries")
    return "worst relative RMS error over the entries"


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(opts: FitOptions, dofs, total: int):
    """A tqdm bar over the orders of one block (stderr), or one that does nothing."""
    if not opts.progress:
        return _NoBar()
    import sys

    from tqdm import tqdm

    return tqdm(total=total, desc=f"order auto, block {'/'.join(dofs)}", unit="fit",
                leave=False, file=sys.stderr)


def _auto_order(omega, Kb, dofs, opts: FitOptions, unit: float) -> BlockFit:
    """The order of a sound fit that reaches ``opts.tolerance`` in the fit's own measure,
    trying 1 .. ``opts.max_order``: the first that reaches it, or a higher one while each
    higher order divides the error by ``AUTO_GAIN`` (the tolerance is a bound, not a
    target: a table made from a rational model is recovered at its true order, to
    round-off), ending after ``AUTO_PAST`` orders without that gain; the scan also ends
    once ``AUTO_PLATEAU`` orders in a row have not lowered the error by the factor
    ``AUTO_KNEE``.  If no order reaches the tolerance, the smallest sound order within
    ``AUTO_KNEE`` of the smallest error reached.

    Sound: vf passive, pade stable after deflation; with response weighting also the
    peaks of the platform's steady-state unbalance response from the block's model within
    ``opts.response_tolerance`` of those straight from the table
    (:func:`soil_fmu.response.peak_deviations`; if no order meets that, the sound orders
    without it, and the notes say so).  No platform enters the choice otherwise.  The
    vector fits are nested (their least-squares error does not rise with the order).  The
    block's notes say which order and why, with every order's error."""
    by_response = opts.method == "vf" and opts.weighting == "response"
    platform = opts.response_platform() if by_response else None
    if opts.method == "vf":
        weightings = _vf_weightings(omega, Kb, dofs, opts)
        limits = fit_limits(omega, Kb) if opts.limits else None
        bar = _progress(opts, dofs, (len(weightings) + 1) * opts.max_order)
        chains = _Chains(omega, Kb, opts, weightings, limits, bar.update)

        def fit(M):
            return _vf_block(omega, Kb, dofs, M, opts, unit, chains, weightings, limits)

        def sound(b):
            return bool(b.passivity["passive"])
        what = "passive"
    else:
        bar = _progress(opts, dofs, opts.max_order)

        def fit(M):
            try:
                return _fit_block(omega, Kb, dofs, dataclasses.replace(opts, order=M), unit)
            except FitError:  # unstable and not deflatable at this order
                return None

        def sound(b):
            return b is not None and b.model.is_stable()
        what = "stable"
    name = _measure_name(opts)
    rows = []  # (block, sound, response deviation or nan)
    best_seen, since = np.inf, 0
    reached = None  # the order chosen once the tolerance is reached (goes on while it gains)
    past = 0  # orders tried since, without a gain of AUTO_GAIN
    for M in range(1, opts.max_order + 1):
        if since >= AUTO_PLATEAU or (reached is not None and past >= AUTO_PAST):
            break  # a plateau, or no gain for AUTO_PAST orders past the tolerance
        blk = fit(M)
        ok = sound(blk)
        since += 1
        if ok and np.isfinite(blk.measure) and blk.measure < best_seen / AUTO_KNEE:
            since = 0
        if ok and np.isfinite(blk.measure):
            best_seen = min(best_seen, blk.measure)
        dev = float("nan")
        if ok and by_response:
            dev = (blk.response_deviation if blk.response_deviation is not None
                   else peak_deviation(omega, Kb, blk.model, dofs, platform))
        rows.append((blk, ok, dev))
        bar.update()
        peaks_ok = not by_response or dev <= opts.response_tolerance
        good = ok and peaks_ok and blk.measure <= opts.tolerance
        if reached is None:
            if good:
                reached, first = (blk, dev), M
            continue
        past += 1
        if good and reached[0].measure > AUTO_ROUNDOFF \
                and blk.measure < reached[0].measure / AUTO_GAIN:
            reached, past = (blk, dev), 0
    if reached is not None:
        bar.close()
        blk, dev = reached
        gained = blk.order > first
        blk.notes.insert(0, f"order {blk.order} chosen automatically: " + (
            f"the {what} fit reaches the tolerance {opts.tolerance:.2%} at order {first} "
            f"and its error falls by at least {AUTO_GAIN:g}x per order up to {blk.order}"
            if gained else f"the smallest whose {what} fit reaches the tolerance "
            f"{opts.tolerance:.2%}") + f" ({name}: {blk.measure:.3%}; "
            f"the next {len(rows) - blk.order} order(s) gain less than {AUTO_GAIN:g}x)"
            + (f" with the response peaks within {opts.response_tolerance:.2%} ({dev:.2%})"
               if by_response else ""))
        return blk
    bar.close()

    def row_text(M, b, ok, d):
        if not ok:
            return f"{M}: not {what}"
        return f"{b.order}: {b.measure:.2%}" + (f", peaks {d:.2%}" if by_response else "")
    listing = "; ".join(row_text(M + 1, b, ok, d) for M, (b, ok, d) in enumerate(rows))
    rows = [(b, ok and np.isfinite(b.measure), d) for b, ok, d in rows]
    if not any(ok for _, ok, _ in rows) and any(b is not None and not np.isfinite(b.measure)
                                                for b, _, _ in rows):
        raise FitError(f"block {dofs}: non-finite fit errors at every sound order (an "
                       "extreme or non-finite value in the table?); check the table")
    good = [(b, d) for b, ok, d in rows
            if ok and (not by_response or d <= opts.response_tolerance)]
    caveat = ""
    if not good:
        good = [(b, d) for b, ok, d in rows if ok]
        if by_response:
            caveat = (f" (no {what} order reproduces the response peaks within "
                      f"{opts.response_tolerance:.2%})")
    if not good:
        raise FitError(f"block {dofs}: no order up to {opts.max_order} gives a {what} "
                       f"{opts.method} fit; try another method or check the table")
    smallest = min(b.measure for b, _ in good)
    best, dev = next((b, d) for b, d in good if b.measure <= AUTO_KNEE * smallest)
    tried_to = len(rows)
    best.notes.insert(0, f"order {best.order} chosen automatically: no order up to "
                      f"{tried_to} reaches the tolerance {opts.tolerance:.2%}"
                      + (f" (the error stopped falling; --max-order {opts.max_order})"
                         if tried_to < opts.max_order else "") + "; this is "
                      f"the smallest {what} one" + (
                          f" with the response peaks within {opts.response_tolerance:.2%}"
                          f"{caveat}" if by_response else "")
                      + f" whose error is within {AUTO_KNEE:g}x of the smallest reached "
                      f"({smallest:.3%}; {name}): {best.measure:.3%}"
                      + (f", peaks {dev:.2%}" if by_response else "") + f"; tried: {listing}")
    return best


#: between-rows check: an interval is reported where the model and the table's
#: interpolation differ by more than this factor times the block's local RMS error at the
#: rows, and by at least BETWEEN_FLOOR (local relative error)
BETWEEN_FACTOR = 2.0
BETWEEN_FLOOR = 0.05
#: ... or where the table itself changes by more than BETWEEN_FLOOR over the interval and
#: by more than this factor of its change over a neighbouring interval (a jump, a kink)
BETWEEN_JUMP = 3.0


def between_rows(blk: BlockFit, points: int = 3) -> list[dict]:
    """Where the table does not tell what the model should do: the intervals between
    consecutive rows in which the model and the table's cubic-spline interpolation (of
    Re and Im, :func:`soil_fmu.response.table_interpolant`) differ by more than
    ``BETWEEN_FACTOR`` times the block's local RMS error at the rows and at least
    ``BETWEEN_FLOOR`` (local relative error, :func:`component_errors`), at ``points``
    points inside each interval, or over which the table itself jumps (it changes by
    more than ``BETWEEN_FLOOR`` of the entry's size, and by more than ``BETWEEN_JUMP``
    times as much as over a neighbouring interval: a kink, where a quiet range ends).
    There the table changes faster than its rows resolve (a stratum's cut-off or a
    resonance between them, the steep rise of the radiation
    damping above a near-static row): where exactly is not in the data, and rows in that
    interval would decide.

    Returns
    -------
    list of dict
        ``{"omega": [lo, hi], "entry": name, "deviation": float, "why": str}``, one per
        interval: the deviation of the model from the interpolation, or the table's jump.
    """
    from .response import table_interpolant

    om = np.asarray(blk.omega, float)
    order = np.argsort(om)
    om, K = om[order], blk.K_data[order]
    if len(om) < 4:
        return []
    frac = np.arange(1, points + 1) / (points + 1)
    inner = (om[:-1, None] + np.diff(om)[:, None] * frac[None]).ravel()
    Kt = table_interpolant(om, K)(inner)
    Km = blk.model.frequency_response(inner)
    n = len(blk.dofs)
    d = np.abs(np.diagonal(Kt, axis1=1, axis2=2))
    with np.errstate(all="ignore"):  # a table near the float range: refused elsewhere
        scale = np.sqrt(d[:, :, None]) * np.sqrt(d[:, None, :])
        local = (np.abs(Km - Kt) / np.maximum(scale, 1e-300)).reshape(len(om) - 1, points,
                                                                       n, n)
        # the table's own change over each interval, relative to the local size
        dr = np.abs(np.diagonal(K, axis1=1, axis2=2))
        rows_scale = np.sqrt(dr[:, :, None]) * np.sqrt(dr[:, None, :])
        step = np.abs(np.diff(K, axis=0)) / np.maximum(rows_scale[:-1], 1e-300)
    limit = max(BETWEEN_FACTOR * worst_error(blk.errors, "local_rms"), BETWEEN_FLOOR)
    out = []
    for k in range(len(om) - 1):
        worst = local[k].max(axis=0)
        i, j = np.unravel_index(int(np.argmax(worst)), worst.shape)
        near = [step[m] for m in (k - 1, k + 1) if 0 <= m < len(step)]
        jump = step[k] * (step[k] > BETWEEN_FLOOR) * np.any(
            [step[k] > BETWEEN_JUMP * s_ for s_ in near], axis=0)
        a, b = np.unravel_index(int(np.argmax(jump)), jump.shape)
        gap = {"omega": [float(om[k]), float(om[k + 1])]}
        if worst[i, j] > limit:
            out.append({**gap, "entry": entry_name(blk.dofs[min(i, j)], blk.dofs[max(i, j)]),
                        "deviation": float(worst[i, j]), "why": "model and interpolation differ"})
        elif jump[a, b] > 0:
            out.append({**gap, "entry": entry_name(blk.dofs[min(a, b)], blk.dofs[max(a, b)]),
                        "deviation": float(jump[a, b]), "why": "the table jumps"})
    return out


def max_auto_order(n_frequencies: int, n_dofs: int, limit: int) -> int:
    """The highest order that order "auto" tries on a block of ``n_dofs`` DOFs with
    ``n_frequencies`` rows: at most half of the data's real values may be parameters of
    the fit (``n_e`` fitted entries, ``M`` poles with ``n_e M`` residue entries:
    ``M (n_e + 1) <= n_f n_e``), so that a coarse table is not interpolated by a model
    that wiggles between its rows; and at most ``limit``."""
    ne = n_dofs * (n_dofs + 1) // 2
    return max(1, min(limit, (n_frequencies * ne) // (ne + 1)))


def fit_table(table: ImpedanceTable, options: FitOptions | None = None, *, es=None,
              diameter=None, cs=None, hysteretic_damping: float = 0.0) -> FitResult:
    """Fit every block of ``table`` and combine them into one :class:`SoilModel`.

    Parameters
    ----------
    table : ImpedanceTable
        Dimensionless (``a0``) or SI (``omega``).
    options : FitOptions, optional
        Method, orders, scaling length, deflation, passivity enforcement.
    es, diameter, cs : float, optional
        Es [Pa], d [m], cs [m/s] to convert a dimensionless table (eq. 8).
    hysteretic_damping : float
        ``zeta`` of ``Es* = Es (1 + i zeta)``.

    Returns
    -------
    FitResult
        The model (scaled SI units, ``docs/contracts.md``) and, per block, the errors
        (max abs and discrete L2 like the paper's section 2, relative RMS), deflation and
        passivity.
    """
    opts = options or FitOptions()
    if opts.method not in METHODS:
        raise FitError(f"unknown method {opts.method!r}; choose one of {', '.join(METHODS)}")
    six = isinstance(table, MatrixTable)
    if six and table.is_planar():  # the planar DOFs: the planar model, as from zz..rr
        table, six = table.to_planar(), False
    if six and opts.method == "vf" and opts.weighting == "response":
        raise FitError(f"{table.source}: `weighting=response` weighs by the planar "
                       "platform's response; a six-DOF table takes `weighting=relative` "
                       "or `uniform`")
    si = table.to_si(es, diameter, cs, hysteretic_damping)
    if opts.symmetrize:
        si = si.symmetrized()
    dofs, K = si.scaled_matrix(opts.scaling_length)
    big = float(np.abs(K).max())
    if not 1e-100 < big < 1e100:
        raise FitError(f"{table.source}: the table's values reach {big:.3g} N/m (scaled SI): "
                       "outside what the fit's least squares (which square them) can take; "
                       "check the units of the table")
    omega = si.frequency
    if es is not None and diameter is not None:
        unit = (float(es) * float(diameter), "Es d")
    else:
        unit = (1.0, "N/m")
    blocks = []
    if six:  # the blocks the data couple, in the model's names
        block_dofs = [[model_dof(d) for d in b] for b in si.blocks()]
    else:
        block_dofs = split_blocks(dofs)
    for bd in block_dofs:
        M = opts.order_for(bd)
        bopts = opts
        if M == "auto":  # the data bound the orders tried
            if opts.method == "vf":
                M = max_auto_order(len(omega), len(bd), opts.max_order)
            else:
                M = max(1, min(opts.max_order, 2 * len(omega) - 5))
                while M > 1 and minimum_samples(M) > len(omega):
                    M -= 1
            bopts = dataclasses.replace(opts, max_order=M)
        if opts.method == "pade":
            need = minimum_samples(M)
        else:  # no more parameters (M poles, M residues per entry) than real data values
            ne = len(bd) * (len(bd) + 1) // 2
            need = max((M + 3) // 2 + 1, math.ceil(M * (ne + 1) / (2 * ne)))
        if len(omega) < need:
            raise FitError(
                f"{table.source}: {len(omega)} frequencies are fewer than the {need} the "
                f"{opts.method} fit of order {M} needs; lower `order`")
        idx = [dofs.index(d) for d in bd]
        Kb = K[:, idx][:, :, idx]
        if opts.keep_damping_from is not None:
            blk = _fit_with_relaxation(omega, Kb, bd, bopts, unit[0])
        else:
            blk = _fit_block(omega, Kb, bd, bopts, unit[0])
        if opts.method == "vf" and blk.order > 0 and blk.relaxation is None:
            _causality_note(blk, unit[0], opts.weighting)
        if blk.limits is None:
            blk.limits = _limits_meta(None, blk.model, omega, Kb)
        blocks.append(blk)
    meta = {
        "method": opts.method,
        "source": table.source,
        "source_comments": table.comments,
        "conversion": {"Es_Pa": es, "d_m": diameter, "cs_m_s": cs,
                       "hysteretic_damping": hysteretic_damping},
        "symmetrized": opts.symmetrize,
        "weighting": opts.weighting if opts.method == "vf" else None,
        "limits_honoured": bool(opts.method == "vf" and opts.limits),
        "keep_damping_from_hz": opts.keep_damping_from,
        "error_unit": unit[1],
        "band": fitted_band(omega),
        "blocks": [_block_meta(b) for b in blocks],
    }
    model = SoilModel.combine([b.model for b in blocks], metadata=meta)
    conv = ({"es": float(es), "diameter": float(diameter), "cs": float(cs)}
            if None not in (es, diameter, cs) else None)
    return FitResult(model, blocks, unit, table, opts, conv)


def _fit_with_relaxation(omega, Kb, dofs, opts: FitOptions, unit: float) -> BlockFit:
    """The block with its low-frequency loss factor held from ``opts.keep_damping_from``
    [Hz] up (:mod:`soil_fmu.relaxation`): the table's elastic part
    ``K_ij / sqrt((1 + i eta_i)(1 + i eta_j))`` (``eta_i`` each DOF's frequency-independent
    loss at the lowest rows, :func:`~soil_fmu.relaxation.dof_losses`) fitted as any table,
    between the causal constant-loss factors ``diag(S(s))`` of relaxation terms spread from F
    to the top row (:func:`~soil_fmu.relaxation.diagonal_factor`,
    :func:`~soil_fmu.relaxation.two_sided`).  The block's data, errors and response check
    are then against the causal target ``S_i K_el,ij S_j``, equal to the table at F; its
    ``relaxation`` gives the drift of ``Re K`` the held loss demands."""
    from .relaxation import diagonal_factor, dof_losses, factor_response, two_sided

    f = float(opts.keep_damping_from)
    top = float(np.max(omega))
    if not (math.isfinite(f) and 0 < 2 * math.pi * f < top):
        raise FitError(f"keep_damping_from = {f!r} Hz must be positive and below the "
                       f"table's top row ({top / (2 * math.pi):.4g} Hz)")
    etas = dof_losses(omega, Kb)
    if not np.any(etas > 0):
        raise FitError(f"block {dofs}: the table has no frequency-independent damping at its "
                       "lowest rows (Im K ~ H0 + Omega C through them gives H0 = 0): there "
                       "is no loss to keep; fit without keep_damping_from")
    w, res, d = diagonal_factor(2 * math.pi * f, top, etas)
    h = np.sqrt(1 + 1j * etas)
    K_el = Kb / (h[None, :, None] * h[None, None, :])
    blk = _fit_block(omega, K_el, dofs, opts, unit)
    S = factor_response(omega, w, res, d)  # (nf, n)
    T = K_el * S[:, :, None] * S[:, None, :]
    model = two_sided(blk.model, w, res, d)
    blk.model, blk.K_data = model, T
    blk.errors = component_errors(T, model.frequency_response(omega), dofs, unit)
    rep = check_passivity(model, omega)
    rep.passive = rep.passive and passivity_problem(model) is None
    blk.passivity = rep.to_dict()
    lo, hi = int(np.argmin(omega)), int(np.argmax(omega))
    re = np.diagonal(Kb.real, axis1=1, axis2=2)
    drift = {"zero": np.diag(model.static_stiffness()) / re[lo],
             "lowest_row": np.diagonal(T[lo].real) / re[lo],
             "top_row": np.diagonal(T[hi].real) / re[hi]}
    blk.relaxation = {"omega_f": 2 * math.pi * f, "eta": etas.tolist(), "dofs": list(dofs),
                      "relaxation_rad_s": w.tolist(), "states": 2 * len(w) * len(dofs),
                      "drift": {k: v.tolist() for k, v in drift.items()}}
    blk.notes.insert(0, (
        f"loss factor held from {f:g} Hz ({2 * math.pi * f:.4g} rad/s) to the top row: the "
        "table's frequency-independent loss at its lowest rows, "
        + ", ".join(f"{entry_name(dd, dd)} {e:.3f}" for dd, e in zip(dofs, etas))
        + f", by {len(w)} relaxation terms per side ({2 * len(w) * len(dofs)} states, "
        f"{w[0]:.3g}-{w[-1]:.3g} rad/s) around the fit of its elastic part "
        "K_ij / sqrt((1 + i eta_i)(1 + i eta_j)). Causality then demands a "
        f"drift of Re K (equal to the table's at {f:g} Hz): the model follows the table made "
        "causal, and the errors and the response check are against it"))
    return blk


def _causality_note(blk: BlockFit, unit: float, weighting: str) -> None:
    """How much of the block's error is the price of a stable (causal) model: the same
    order fitted with unstable poles allowed (no time-domain model can have them; the
    limits free, the entries weighted as the fit's; from the linear and logarithmic starts,
    not the nested ones, which would cost the whole chain of lower orders again), its
    error and unstable poles, in ``blk.causality`` and a note."""
    relative = weighting == "relative"
    key = "local_rms" if relative else "rel_rms"
    free = fit_vector(blk.omega, blk.K_data, blk.order, stable=False, nested=False,
                      weighting="relative" if relative else "rms")
    err = worst_error(component_errors(blk.K_data, free.evaluate(blk.omega), blk.dofs,
                                       unit), key)
    unstable = int(sum(1 if p.imag == 0 else 2 for p in free.poles if p.real >= 0))
    stable = (worst_error(blk.errors, key) if relative or blk.uniform_error is None
              else blk.uniform_error)
    blk.causality = {"order": blk.order, "measure": key, "unstable_allowed": err,
                     "unstable_poles": unstable, "stable": stable}
    if unstable and err < 0.5 * stable:
        what = ("local relative error" if relative else
                "relative RMS error of the best passive fit weighted uniformly")
        blk.notes.append(
            f"causality: at this order the {what} is {stable:.3%} (RMS), "
            f"with unstable poles allowed {err:.3%} ({unstable} unstable poles, which no "
            "time-domain model can have): part of the table is not causal (e.g. "
            "frequency-independent material damping), and no stable model follows it")


def _block_meta(b: BlockFit) -> dict:
    return {
        "dofs": b.dofs,
        "method": b.method,
        "order": b.order,
        "states": b.model.n_states,
        "errors": b.errors,
        "errors_before_deflation": b.errors_before_deflation,
        "errors_after_deflation_before_refit": b.errors_after_deflation,
        "deflated_eigenvalues": [{"original": o, "shifted": s} for o, s in b.deflated],
        "passivity": b.passivity,
        "passivity_before_enforcement": b.passivity_before,
        "max_real_pole": b.model.max_real_pole(),
        "ls_condition": b.condition,
        "causality": b.causality,
        "limits": b.limits,
        "relaxation": b.relaxation,
        "between_rows": between_rows(b),
        "notes": b.notes,
    }
