"""The frequency band of a soil model: the rows it was fitted on, and what it does beyond.

A rational model is defined at every frequency, but the table behind it only from its
lowest to its highest row.  The fit writes that band into the model
(``metadata["band"]``, docs/contracts.md); every command that runs the rotor past the
top row says so in one line (:func:`band_warning`), because there nothing checks the
model: it follows its own asymptote

    K(i Omega) -> D0 + i Omega D1      (Omega -> infinity),

with ``D1`` the high-frequency damping taken from the table's top row (kept within the
fit's bound, :mod:`soil_fmu.limits`) and ``D0`` the model's.  How far the model still is
from that asymptote at a few multiples of the top row is :func:`beyond_band`, which the
fit report prints.  Below the lowest row the model is held to the table's static
stiffness ``K(0)`` (:mod:`soil_fmu.limits`), so the band's lower end warns nobody.

Frequencies in rad/s, the model's scaled units (docs/contracts.md).
"""

from __future__ import annotations

import numpy as np

#: how a model extrapolates above its band (the report's and the warnings' wording)
EXTRAPOLATION_RULE = ("above the top row the model follows its asymptote K -> D0 + i Omega "
                      "D1 (D1 from the table's top row, within the fit's bound); no data "
                      "checks it there")
#: multiples of the top row at which the fit report gives what the model does
BEYOND_FACTORS = (1.25, 2.0, 5.0)
#: a speed counts as inside the band up to this relative excess (round-off of a0 * cs / d)
BAND_SLACK = 1e-9


def fitted_band(omega) -> dict:
    """The band record a fit writes into ``metadata["band"]``.

    Parameters
    ----------
    omega : array_like, shape (nf,)
        The table's frequencies [rad/s] (SI, after the a0 conversion).

    Returns
    -------
    dict
        ``{"omega_min", "omega_max"}`` [rad/s], ``"rows"``, ``"unit"`` and
        ``"extrapolation"`` (:data:`EXTRAPOLATION_RULE`).
    """
    omega = np.asarray(omega, float)
    return {"omega_min": float(omega.min()), "omega_max": float(omega.max()),
            "rows": int(omega.size), "unit": "rad/s", "extrapolation": EXTRAPOLATION_RULE}


def model_band(model) -> tuple[float, float] | None:
    """``(omega_min, omega_max)`` [rad/s] the model was fitted on, or None for a model
    that does not say (written before the band was recorded, or by hand)."""
    band = (getattr(model, "metadata", None) or {}).get("band")
    try:
        lo, hi = float(band["omega_min"]), float(band["omega_max"])
    except (TypeError, KeyError, ValueError):
        return None
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo < hi):
        return None
    return lo, hi


def scaled_band(band: dict | None, factor: float) -> dict | None:
    """The band record of a model whose frequencies are ``factor`` times this one's
    (:meth:`soil_fmu.model.SoilModel.scaled_stiffness`: ``sqrt(alpha)``)."""
    if not isinstance(band, dict) or "omega_max" not in band:
        return band
    return {**band, "omega_min": float(band["omega_min"]) * factor,
            "omega_max": float(band["omega_max"]) * factor}


def band_description(band) -> str:
    """The band as the FMUs' modelDescription says it: ``"fitted band 0.2-200 rad/s
    (...)"``, or that the model does not record one.  ``band`` is
    :func:`model_band`'s pair or None."""
    if band is None:
        return "fitted band not recorded in the model"
    return (f"fitted band {band[0]:.6g}-{band[1]:.6g} rad/s (the table's rows); "
            f"{EXTRAPOLATION_RULE}")


def band_warning(model, speed: float, what: str = "the rotor",
                 source: str = "the soil model") -> str | None:
    """One line when ``speed`` [rad/s] lies above the model's band, else None.

    Parameters
    ----------
    model : SoilModel
    speed : float
        The highest rotor speed (or frequency) the run or analysis reaches [rad/s].
    what : str
        What reaches it (``"the rotor"``, ``"the Campbell diagram"``).
    source : str
        How the line names the model.

    Returns
    -------
    str or None
    """
    band = model_band(model)
    if band is None or not speed > band[1] * (1 + BAND_SLACK):
        return None
    lo, hi = band
    return (f"{what} reaches {speed:.4g} rad/s, above the band of {source} "
            f"({lo:.4g}-{hi:.4g} rad/s, the table's rows): {EXTRAPOLATION_RULE}; fit a "
            f"table with rows up to {speed:.4g} rad/s to know")


def beyond_band(model, factors=BEYOND_FACTORS) -> list[dict]:
    """What the model does above its band, per diagonal entry and multiple of the top row.

    At ``Omega = f Omega_max`` the model's ``Re K`` against its value at the top row, and
    its ``Im K / Omega`` against ``D1`` (the asymptote's damping): the model follows the
    stated rule (:data:`EXTRAPOLATION_RULE`) where the second ratio is near 1.

    Returns
    -------
    list of dict
        ``{"factor", "omega" [rad/s], "entry" (DOF), "re_ratio", "damping_ratio"}``;
        empty without a band.
    """
    band = model_band(model)
    if band is None:
        return []
    top = band[1]
    omega = np.array([top] + [f * top for f in factors])
    K = model.frequency_response(omega)
    out = []
    for i, d in enumerate(model.dofs):
        re0 = K[0, i, i].real
        d1 = model.D1[i, i]
        for f, w, k in zip(factors, omega[1:], K[1:, i, i]):
            out.append({"factor": float(f), "omega": float(w), "entry": d,
                        "re_ratio": float(k.real / re0) if re0 else float("nan"),
                        "damping_ratio": float(k.imag / w / d1) if d1 > 0 else float("nan")})
    return out
