"""The six-DOF rigid platform of the kernel: its mass matrix against the kinematics of
point masses, the paper's platform in its plane, the unbalance of a turned rotor, the
gyroscopic whirl against its closed form, and the platform file's refusals."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import linalg

from ssi_kernel.platform import Platform, unbalance_forces
from ssi_kernel.rigid_platform import Body, PlatformFileError, RigidPlatform, Rotor, skew


def _cloud(seed, n=40):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n, 3)) * [1.5, 0.8, 0.4] + rng.normal(size=3) * 2
    m = rng.uniform(10.0, 100.0, n)
    return p, m


def test_mass_matrix_equals_the_kinetic_energy_of_its_points():
    """A body made of point masses: the 6 x 6 matrix from its mass, centre and inertia
    (parallel axes) against sum m_i J_i^T J_i with J_i = [I, -[p_i]x], each point's
    velocity u' + phi' x p_i."""
    for seed in range(3):
        p, m = _cloud(seed)
        c = (m[:, None] * p).sum(0) / m.sum()
        d = p - c
        Ic = sum(mi * (di @ di * np.eye(3) - np.outer(di, di)) for mi, di in zip(m, d))
        M = Body(m.sum(), tuple(c), tuple(map(tuple, Ic))).mass_matrix()
        direct = np.zeros((6, 6))
        for mi, pi in zip(m, p):
            J = np.hstack([np.eye(3), -skew(pi)])
            direct += mi * J.T @ J
        assert np.abs(M - direct).max() < 4e-15 * np.abs(direct).max()  # 3.8e-16 here
        assert np.allclose(M, M.T) and np.linalg.eigvalsh(M)[0] > 0


def test_the_paper_platform_in_its_plane_is_the_planar_one():
    """In (uz, ux, ry) the default platform's mass matrix is the planar J (L = 1, the
    physical rocking) and its unbalance the planar forces (eq. 19-20), to round-off."""
    P = RigidPlatform.paper()
    M = P.mass_matrix()
    ix = [2, 0, 4]  # uz, ux, ry = w, u, phi
    J = Platform(L=1.0).mass_matrix(["w", "u", "phiL"])
    assert np.abs(M[np.ix_(ix, ix)] - J).max() <= 1e-15 * np.abs(J).max()  # 0 here
    omega, beta, psi = np.array([30.0, 150.0]), np.array([1.0, 0.0]), np.array([0.3, 2.1])
    F = P.rotor.unbalance(omega, beta, psi)
    fw, fu, fphi, *_ = unbalance_forces(6000.0 * 5e-3 / 6, 5.0, omega, beta, psi)
    assert np.allclose(F[:, ix], np.stack([fw, fu, fphi], -1), rtol=1e-14, atol=0)
    assert np.all(F[:, [1, 3, 5]] == 0)  # nothing out of the plane


def test_a_turned_off_centre_rotor_loads_every_dof():
    """Axis turned by 30 degrees in the horizontal plane, rotor off the centre: the force
    turns in the plane normal to the axis (F . a = 0, |F| = m e omega^2 at constant
    speed), its moment about B is r x F, and a spin-up's drive reaction is -J_p beta a."""
    th = math.radians(30)
    a = (math.cos(th), math.sin(th), 0.0)
    rotor = Rotor(Body(500.0, (1.2, -0.7, 2.0), ((40.0, 0, 0), (0, 60.0, 0), (0, 0, 40.0))),
                  a, 2e-3, polar_inertia=25.0)
    psi = np.linspace(0, 2 * np.pi, 13)
    F = rotor.unbalance(100.0, 0.0, psi)
    assert np.abs(F[:, :3] @ np.array(a)).max() < 1e-12 * 500 * 2e-3 * 1e4
    assert np.allclose(np.linalg.norm(F[:, :3], axis=1), 500 * 2e-3 * 1e4, rtol=1e-14)
    assert np.allclose(F[:, 3:], np.cross([1.2, -0.7, 2.0], F[:, :3]), rtol=0, atol=1e-9)
    assert np.count_nonzero(np.abs(F).max(0) > 1.0) == 6  # every DOF is loaded
    spin = rotor.unbalance(0.0, 3.0, 0.0)  # at rest, accelerating: psi = 0
    drive = -25.0 * 3.0 * np.array(a)
    assert np.allclose(spin[3:], np.cross([1.2, -0.7, 2.0], spin[:3]) + drive, atol=1e-12)


def test_gyroscopic_whirl_of_a_symmetric_rocking_pair():
    """A platform whose bodies sit at B (no translation-rotation coupling), spinning about
    y, on springs k about x and z: the rocking pair splits into the forward and backward
    whirl w = (+-J_p omega + sqrt(J_p^2 omega^2 + 4 I_t k)) / (2 I_t), from the
    quadratic eigenvalues of M s^2 + G s + K (companion form)."""
    It, Jp, k, omega = 3000.0, 800.0, 4e7, 150.0
    foundation = Body(10000.0, (0.0, 0.0, 0.0), ((It - 500, 0, 0), (0, 4000.0, 0),
                                                 (0, 0, It - 500)))
    rotor = Rotor(Body(1000.0, (0.0, 0.0, 0.0), ((500.0, 0, 0), (0, 900.0, 0),
                                                 (0, 0, 500.0))), (0.0, 1.0, 0.0), 1e-3, Jp)
    P = RigidPlatform(foundation, rotor)
    M, G = P.mass_matrix(), P.rotor.gyroscopic(omega)
    assert np.allclose(G, -G.T)
    K = np.diag([1e9, 1e9, 1e9, k, 1e10, k])
    n = 6
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K),
                                                 -np.linalg.solve(M, G)]])
    lam = linalg.eigvals(A)
    w = np.sort(np.abs(lam.imag[lam.imag > 0]))
    s = math.sqrt(Jp ** 2 * omega ** 2 + 4 * It * k)
    forward, backward = (Jp * omega + s) / (2 * It), (-Jp * omega + s) / (2 * It)
    for target in (forward, backward):
        assert np.min(np.abs(w - target)) < 1e-14 * target  # 4e-16 here
    assert forward > math.sqrt(k / It) > backward  # the spin splits the pair


def test_the_default_platform_file_round_trip_and_refusals(tmp_path):
    good = {"foundation": {"mass": 18000.0, "centre_of_mass": [0, 0, 0.2],
                           "inertia": [[59240, 0, 0], [0, 59240, 0], [0, 0, 118000]]},
            "rotor": {"mass": 6000.0, "position": [0, 0, 5.0], "axis": [0, 1, 0],
                      "eccentricity": 5e-3 / 6, "inertia": [[23000, 0, 0], [0, 46000, 0],
                                                             [0, 0, 23000]]}}
    path = tmp_path / "p.json"
    path.write_text(json.dumps(good))
    P = RigidPlatform.from_file(path)
    assert np.allclose(P.mass_matrix(), RigidPlatform.paper().mass_matrix(), rtol=1e-12)

    def refused(change, match):
        data = json.loads(json.dumps(good))
        change(data)
        with pytest.raises(PlatformFileError, match=match):
            RigidPlatform.from_dict(data, "p.json")

    refused(lambda d: d["rotor"].update(spin=1), r"unknown key 'rotor.spin'")
    refused(lambda d: d.pop("foundation"), r"'foundation' is missing")
    refused(lambda d: d["rotor"].pop("axis"), r"'rotor.axis' is missing")
    refused(lambda d: d["rotor"].update(axis=[0, 0, 1]), r"'rotor.axis' .* horizontal unit")
    refused(lambda d: d["rotor"].update(axis=[0, 2, 0]), r"'rotor.axis' .* horizontal unit")
    refused(lambda d: d["foundation"]["inertia"][0].__setitem__(1, 5.0),
            r"'foundation.inertia' is not symmetric")
    refused(lambda d: d["rotor"].update(inertia=[[1, 0, 0], [0, -1, 0], [0, 0, 1]]),
            r"'rotor.inertia' is not positive definite")
    refused(lambda d: d["rotor"].update(position=[0, 5]), r"'rotor.position' has shape")
    refused(lambda d: d["rotor"].update(mass=-1), r"'rotor.mass' = -1 must be a positive")
    refused(lambda d: d["rotor"].update(polar_inertia=-3), r"'rotor.polar_inertia'")
    refused(lambda d: d["foundation"].update(mass=float("nan")), r"'foundation.mass'")
    with pytest.raises(PlatformFileError, match="not found"):
        RigidPlatform.from_file(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(PlatformFileError, match="not valid JSON"):
        RigidPlatform.from_file(tmp_path / "bad.json")


def test_the_scaled_platform_is_the_planar_one_and_its_phasor_the_unbalance():
    """On the soil model's DOFs (rotations times L) the paper's platform is the planar
    one exactly (mass matrix and harmonic force, L = 5 m); the check platform's phasor
    ``Re(F^ e^{i psi})`` equals the unbalance of :meth:`Rotor.unbalance` at constant speed,
    divided by S = diag(1, 1, 1, L, L, L); turning the rotor keeps its inertia about its
    own axis and its centre's distance from B."""
    from ssi_kernel.rigid_platform import check_platform

    L = 5.0
    sp = RigidPlatform.paper().scaled(L)
    J = Platform(L=L).mass_matrix(["w", "u", "phiL"])
    assert np.abs(sp.mass_matrix(["uz", "ux", "ryL"]) - J).max() <= 1e-12 * np.abs(J).max()
    om = np.array([12.0, 95.0])
    assert np.allclose(sp.harmonic_force(om, ["uz", "ux", "ryL"]),
                       Platform(L=L).harmonic_force(om), rtol=1e-15, atol=0)
    cp = check_platform()
    psi = np.linspace(0.0, 2 * np.pi, 7)
    phasor = cp.scaled(L).harmonic_force([40.0])[0]
    direct = cp.rotor.unbalance(40.0, 0.0, psi) / np.array([1, 1, 1, L, L, L])
    assert np.allclose((phasor[None, :] * np.exp(1j * psi)[:, None]).real, direct,
                       rtol=0, atol=1e-12 * np.abs(direct).max())
    a0 = np.asarray(RigidPlatform.paper().rotor.axis)
    a1 = np.asarray(cp.rotor.axis)
    I0 = np.asarray(RigidPlatform.paper().rotor.body.inertia)
    I1 = np.asarray(cp.rotor.body.inertia)
    assert abs(a1 @ I1 @ a1 - a0 @ I0 @ a0) < 1e-9 and np.allclose(I1, I1.T)
    assert np.allclose(sorted(np.linalg.eigvalsh(I1)), sorted(np.linalg.eigvalsh(I0)))
    with pytest.raises(PlatformFileError, match="horizontal unit vector"):
        RigidPlatform.paper().with_rotor(axis=(0.0, 0.6, 0.8))


def test_the_example_platform_file_is_the_six_dof_studys_platform():
    """examples/platform_off_centre.json (docs/contracts.md) is the platform of the six-DOF
    study in `cosim run`: the same mass matrix and unbalance, to the digits written."""
    from pathlib import Path

    from cosim.study6 import study_platform

    path = Path(__file__).resolve().parents[1] / "examples" / "platform_off_centre.json"
    a, b = RigidPlatform.from_file(path), study_platform()
    assert np.abs(a.mass_matrix() - b.mass_matrix()).max() < 1e-9 * 6000 * 25
    assert np.allclose(a.rotor.unbalance(50.0, 1.0, 0.7), b.rotor.unbalance(50.0, 1.0, 0.7),
                       rtol=1e-14, atol=0)


def test_a_platform_written_as_a_file_reads_back_the_same():
    """``to_dict`` is the platform file of the platform: through JSON and ``from_dict``
    the same bodies, axis and polar inertia."""
    from ssi_kernel.rigid_platform import check_platform

    p = check_platform()
    p = RigidPlatform(p.foundation, Rotor(p.rotor.body, p.rotor.axis, p.rotor.eccentricity, 7.0))
    assert RigidPlatform.from_dict(json.loads(json.dumps(p.to_dict()))) == p
