"""The response check over a family of platforms: is the fit right for any platform?

A fit checked on one platform is right where that platform resonates.  The family is the
given platform (the paper's by default) with its masses and inertias multiplied by
:data:`FACTORS` (eccentricity and heights kept): its resonances sweep the table's band,
and at a resonance the peak depends on ``Im K`` at first order (``|q| ~ F / Im K`` where
``Re K - Omega^2 J ~ 0``).  Per member and DOF the steady unbalance response's peak from
the model against the table's (cubic splines between rows,
:func:`soil_fmu.response.response_check`): the peak's deviation against the frequency of
the table's peak.  A peak at the top of the band (the resonance above the table) is
listed but not counted in :func:`worst` (the band's own warning covers it).

Planar platforms (:class:`ssi_kernel.platform.Platform`); frequencies in rad/s.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .response import response_check

#: the family's factors on the platform's masses and inertias
FACTORS = (0.25, 0.5, 1.0, 2.0, 4.0)
#: points of each response curve's grid before its peaks are refined
FAMILY_POINTS = 600


def scaled_platform(platform, factor: float):
    """``platform`` with ``m_r, J_r, m_f, J_f`` times ``factor``."""
    return dataclasses.replace(platform, m_r=platform.m_r * factor, J_r=platform.J_r * factor,
                               m_f=platform.m_f * factor, J_f=platform.J_f * factor)


def family_check(blocks, platform, factors=FACTORS, points: int = FAMILY_POINTS) -> list[dict]:
    """The family's peaks, model against table, per block, member and DOF.

    Parameters
    ----------
    blocks : iterable of (omega, K, model, dofs)
        Per decoupled block the table's frequencies [rad/s] (nf,), its data (nf, n, n)
        [N/m] (scaled), the block's model and DOFs.
    platform : ssi_kernel.platform.Platform
    factors : sequence of float
    points : int

    Returns
    -------
    list of dict
        ``{"factor", "dof", "omega" (the table's peak) [rad/s], "peak_deviation"
        (model / table - 1), "edge" (the table's peak at the top of the band)}``.
    """
    rows = []
    for omega, K, model, dofs in blocks:
        top = float(np.max(omega))
        for f in factors:
            check = response_check(omega, K, model, dofs, scaled_platform(platform, f),
                                   points=points)
            for d, c in check.items():
                rows.append({"factor": float(f), "dof": d, "omega": c["omega_table"],
                             "peak_deviation": c["peak_deviation"],
                             "edge": bool(c["omega_table"] >= top * (1 - 1e-6))})
    return rows


def worst(rows) -> dict | None:
    """The row of the largest ``|peak_deviation|`` among the peaks inside the band, or
    None if there is none."""
    inner = [r for r in rows if not r["edge"]]
    return max(inner, key=lambda r: abs(r["peak_deviation"])) if inner else None
