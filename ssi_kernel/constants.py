"""Constants shared by the project and the FMUs: the DOF order, the paper's data, and
the numerical constants of the steppers (one definition each)."""

#: generalized DOFs in their fixed order: vertical w, horizontal u, rocking phiL = phi L [m]
DOF_ORDER = ("w", "u", "phiL")

#: the FMUs' physical port of each DOF: w, u [m] and the rocking angle phi [rad] (its
#: force f_phi is the moment [N m]); the scaled phiL = phi L stays inside the models
PORT_OF_DOF = {"w": "w", "u": "u", "phiL": "phi"}
DOF_OF_PORT = {v: k for k, v in PORT_OF_DOF.items()}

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

#: degree of the polynomials onto which the coupling projects force and velocity
PROJECTION_DEGREE = 2
