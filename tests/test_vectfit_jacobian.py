"""The variable-projection refinement's analytic Jacobian (Golub & Pereyra) against
central differences of the residual itself, with the fit's bounds active and free."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize._numdiff import approx_derivative

import soil_fmu.vectfit as vectfit
from soil_fmu import datasets
from soil_fmu.limits import bounds, dashpot_limit, static_limit


@pytest.mark.parametrize("block, order, limits", [((0,), 5, True), ((1, 2), 5, True),
                                                  ((1, 2), 4, False)])
def test_the_projected_jacobian_is_the_derivative_of_the_residual(monkeypatch, block,
                                                                  order, limits):
    ds = datasets.get("halfspace")
    si = ds.load().to_si(**ds.conversion).symmetrized()
    _, K = si.scaled_matrix(5.0)
    om = si.frequency
    Kb = K[:, block][:, :, block]
    seen = {}
    refine = vectfit.refine_poles

    def spy(prob, poles, *args, **kwargs):
        seen.setdefault("case", (prob, poles))
        return refine(prob, poles, *args, **kwargs)

    monkeypatch.setattr(vectfit, "refine_poles", spy)
    b = bounds(static_limit(om, Kb), dashpot_limit(om, Kb)) if limits else None
    vectfit.fit_vector(om, Kb, order, weighting="relative", bounds=b, nested=False)
    prob, poles = seen["case"]
    theta, kinds = vectfit._pole_parameters(poles)
    r, J = vectfit._projection(theta, kinds, prob, jacobian=True)
    assert np.array_equal(r, vectfit._projected_residual(theta, kinds, prob))
    fd = approx_derivative(lambda t: vectfit._projection(t, kinds, prob)[0], theta,
                           method="3-point")
    err = np.abs(J - fd).max() / np.abs(fd).max()
    assert err < 1e-8, err  # 1.0e-9, 1.6e-9, 1.2e-9 (2026-12-22): the differences' own error
