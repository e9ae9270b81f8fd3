"""Constants shared by the project and the FMUs: the DOF order, the paper's data, and
the numerical constants of the steppers (one definition each)."""

#: generalized DOFs in their fixed order: vertical w, horizontal u, rocking phiL = phi L [m]
DOF_ORDER = ("w", "u", "phiL")

#: six-DOF models' DOFs in their fixed order: translations ux, uy, uz [m] and the
#: rotations about x, y, z scaled by the length L, rxL = rx L ... [m] (docs/contracts.md)
DOF6_ORDER = ("ux", "uy", "uz", "rxL", "ryL", "rzL")

#: the families of model DOFs, each in its order: a model's DOFs are a subset of one
DOF_FAMILIES = (DOF_ORDER, DOF6_ORDER)

#: the scaled rotations (their force is the moment over L)
SCALED_ROTATIONS = frozenset(("phiL", "rxL", "ryL", "rzL"))

#: the planar DOF that each six-DOF one is, where there is one
PLANAR_OF_DOF6 = {"uz": "w", "ux": "u", "ryL": "phiL"}

#: the FMUs' physical port of each DOF: w, u [m] and the rocking angle phi [rad] (its
#: force f_phi is the moment [N m]); six DOFs: ux, uy, uz [m], rx, ry, rz [rad]; the
#: scaled rotations stay inside the models
PORT_OF_DOF = {"w": "w", "u": "u", "phiL": "phi", "ux": "ux", "uy": "uy", "uz": "uz",
               "rxL": "rx", "ryL": "ry", "rzL": "rz"}
DOF_OF_PORT = {v: k for k, v in PORT_OF_DOF.items()}


def dof_family(dofs):
    """The DOF order (``DOF_ORDER`` or ``DOF6_ORDER``) that holds all of ``dofs``, or
    None if none does (planar and six-DOF names mixed, or unknown names)."""
    for family in DOF_FAMILIES:
        if all(d in family for d in dofs):
            return family
    return None

#: the paper's rotor platform (Cazzani & Ruge 2013, section 4): name -> (value, unit, meaning)
PAPER_PLATFORM = {
    "m_r": (6000.0, "kg", "rotor mass"),
    "J_r": (196000.0, "kg.m2", "rotor mass moment of inertia about the foundation base"),
    "e_r": (5.0 / 6.0 * 1e-3, "m", "rotor eccentricity"),
    "h_r": (5.0, "m", "height of the rotor axis above the foundation base"),
    "m_f": (18000.0, "kg", "foundation mass"),
    "J_f": (59960.0, "kg.m2", "foundation mass moment of inertia about its base"),
    "h_f": (0.4, "m", "thickness of the foundation slab"),
    "L": (5.0, "m", "scaling length of the rocking DOF phiL = phi L"),
}

#: the rotor and slab data a user sets (the scaling length L comes with the soil model)
PLATFORM_INPUTS = tuple(k for k in PAPER_PLATFORM if k != "L")

#: the paper's run-up (eq. 21): beta_r0 [rad/s^2], t_E [s], t_F [s]
PAPER_BETA0, PAPER_T_E, PAPER_T_F = 1.0, 180.0, 250.0

#: scaling length L [m] of eq. (10) when a model does not state one
DEFAULT_SCALING_LENGTH = PAPER_PLATFORM["L"][0]

#: largest substep [s] of the platform's rotor-force integration (cubic Hermite data of
#: the analytic force; relative error about (omega_r h_s)^4 / 384 = 3e-6 at 180 rad/s)
MAX_SUBSTEP = 1e-3

#: default communication step [s] of the FMUs and of the soil's projected-force outputs
DEFAULT_STEP = 1e-3

#: end time [s] used inside the FMUs for a profile whose run has no end of its own
FOREVER = 1e12

#: number of step sizes whose discrete maps a stepper keeps before it starts afresh
MAP_CACHE_SIZE = 64

#: a spinning rotor in a run-up: the gyroscopic matrix G(omega(t)) is held over a block of
#: time (the monolithic solver) or a step (the platform FMUs) at the mid speed, in blocks
#: in which the speed changes by at most this [rad/s]; the FMUs round the mid speed to a
#: multiple of it (their step maps are then reused while the speed stays in one bin)
GYRO_DOMEGA = 0.05

#: degree of the polynomials onto which the coupling projects force and velocity
PROJECTION_DEGREE = 2
