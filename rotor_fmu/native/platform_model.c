/* The rigid rotor platform of the native platform FMU (model side of ssi_kernel/c/model.h).
 *
 * Planar: physical DOFs a subset of w, u [m], phi [rad] (in that order), inertia about
 * the foundation base (Cazzani & Ruge 2013, eq. 23-24) and the unbalance force (eq. 19-20):
 *
 *     J = [[m_t, 0, 0], [0, m_t, S_t], [0, S_t, J_t]],  m_t = m_r + m_f,
 *     S_t = m_r h_r + m_f h_f / 2,  J_t = J_r + J_f,
 *     f_w = m_r e_r (beta cos psi - omega^2 sin psi),  f_u = m_r e_r (beta sin psi +
 *     omega^2 cos psi),  f_phi = h_r f_u [N m].
 *
 * Six DOFs: a subset of ux, uy, uz [m], rx, ry, rz [rad] at the base point B (x, y
 * horizontal, z up), two rigid bodies (foundation: m_f, centre c_f, inertia I_f about it;
 * rotor: m_r, centre r, I_r, horizontal spin axis a = (a_x, a_y, 0), eccentricity e_r,
 * polar inertia J_p), docs/theory.md section 7:
 *
 *     J = sum over bodies [[m I, -m [c]x], [m [c]x, I_c + m (c.c I - c c^T)]],
 *     F_rotor = f_u g_h + f_w g_v - J_p beta g_a,  g_h = [e1; r x e1], g_v = [e_z; r x e_z],
 *     g_a = [0; a],  e1 = a x e_z,
 *     G(omega) = omega G1,  G1 = [[0, 0], [0, -J_p [a]x]]   (gyroscopic, skew).
 *
 * The planar platform is the same with g_h = (0, 1, h_r), g_v = (1, 0, 0) on (w, u, phi),
 * g_a = 0, G1 = 0.  Either way
 *
 *     J v' = F_rotor(t) - K_if q - (C_if + omega(t) G1) v - f,   q' = v,
 *
 * f the force the platform applies to the soil (input), K_if, C_if an interface
 * spring-dashpot carried by the platform.  Speed profiles: 0 run-up (beta0 until t_E,
 * eq. 21), 1 coast-down (omega0 until t_hold, then -beta0 to rest), 2 constant omega0;
 * psi is integrated exactly.
 *
 * Co-simulation: the state is advanced exactly over a step (G1 = 0, or a constant speed:
 * omega(t) G1 is then a constant matrix) for the rotor force as cubic
 * Hermite interpolants on ceil(h / max_substep) substeps (values and rates at the nodes,
 * left limits at the ends) and the soil force given by the inputs: coupling 0,
 * f + df tau; coupling 1, the energy-conserving projection e = pf + SJ d, d being the
 * L2 projection onto quadratics of the platform's velocity over the step (solved inside
 * the step and output as pv0..pv2).  A spinning rotor (J_p > 0) whose speed changes over
 * the step has its G held at the speed of the step's midpoint rounded to a multiple of
 * GYRO_DOMEGA (the maps are reused while the speed stays in one bin).  The same
 * algorithm as ssi_kernel/platform_stepper.py (the Python platform FMU).
 *
 * Model exchange: states [q; v] with the derivatives above (omega(t) exact; inputs f;
 * df, pf unused).
 *
 * Value references (n DOFs): the blocks of platform_config.h (planar) or
 * platform6_config.h (six DOFs), generated from the tables that write the
 * modelDescription (ssi_kernel/fmu_layout.py, PLATFORM_LAYOUT, PLATFORM6_LAYOUT):
 *   the platform's parameters (planar m_r, J_r, e_r, h_r, m_f, J_f, h_f; six DOFs m_f ..
 *   J_p), then beta0, t_E, omega0, t_hold, max_substep (fixed parameters); K_if (n^2),
 *   C_if (n^2), SJ (9 n^2) (fixed parameters); inputs f, df, pf0, pf1, pf2 (n each);
 *   outputs q, v, fr, pv0, pv1, pv2 (n each), omega_r, psi;
 *   der(q) (n), der(v) (n); Integer parameters profile, coupling.  The code relies on
 *   the blocks of each group being consecutive in that order.
 */
#include "model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "linalg.h"
#include "platform6_config.h"
#include "platform_config.h"
#include "resource.h"
#include "stepmap.h"

#define NPAR_MAX PLATFORM6_PAR_COUNT
#define NFULL_MAX 6
#define TIME_TOL 1e-9
/* a spinning rotor in a run-up: G held at the step's mid speed rounded to this [rad/s]
 * (GYRO_DOMEGA of ssi_kernel/constants.py, which the Python platform FMU uses) */
#define GYRO_DOMEGA 0.05
/* a motion this many times its scale (the unbalance response) is a diverging run */
#define RUNAWAY 1e6
/* the most substeps of max_substep in one step (their composition costs O(k n^3)) */
#define MAX_SUBSTEPS 10000

/* the two layouts differ only in their parameter block; the profile's five parameters
 * (beta0, t_E, omega0, t_hold, max_substep) end it, consecutive, in both */
enum { PROF_BETA0, PROF_T_E, PROF_OMEGA0, PROF_T_HOLD, PROF_MAX_SUBSTEP, PROF_COUNT };
typedef char layouts_agree[((int)PLATFORM6_NBLOCKS == (int)PLATFORM_NBLOCKS &&
                            (int)PLATFORM6_Q == (int)PLATFORM_Q &&
                            (int)PLATFORM6_PROFILE == (int)PLATFORM_PROFILE &&
                            PLATFORM_PAR_MAX_SUBSTEP - PLATFORM_PAR_BETA0 == 4 &&
                            PLATFORM6_PAR_MAX_SUBSTEP - PLATFORM6_PAR_BETA0 == 4 &&
                            PLATFORM_PAR_MAX_SUBSTEP == PLATFORM_PAR_COUNT - 1 &&
                            PLATFORM6_PAR_MAX_SUBSTEP == PLATFORM6_PAR_COUNT - 1 &&
                            PLATFORM_PAR_COUNT <= NPAR_MAX) ? 1 : -1];
/* the profile's parameter k (PROF_*) */
#define PROF(m, k) ((m)->par[(m)->npar - PROF_COUNT + (k)])

typedef struct {
    size_t k;  /* substeps */
    double hs; /* substep */
    double *M0; /* 5n x (2n + 4kn + 2n): [q1; v1; d] from [q; v; Fs; dFs; Fe; dFe; f; df] */
    double *M1; /* 5n x (2n + 4kn + 3n): ... from [q; v; Fs; dFs; Fe; dFe; pf] */
} StepMap;

struct Model {
    char guid[128];
    size_t n;
    int six; /* six DOFs (ux .. rz), else planar (w, u, phi) */
    int code[NFULL_MAX]; /* per DOF its index in the full set: 0 w, 1 u, 2 phi; 0 ux .. 5 rz */
    unsigned off[PLATFORM_NBLOCKS + 1]; /* value-reference layout (platform*_config.h) */
    size_t npar; /* PLATFORM_PAR_COUNT or PLATFORM6_PAR_COUNT */
    const char *const *par_names;
    double par[NPAR_MAX];
    double *K_if, *C_if, *SJ;
    int profile, coupling;
    /* derived (rebuilt when a parameter changes) */
    int dirty;
    double me, Jp;
    double gh[NFULL_MAX], gv[NFULL_MAX], ga[NFULL_MAX]; /* force directions on the DOFs */
    double prof_t[3], prof_w[3], prof_b[3], prof_psi[3];
    size_t nprof;
    double *Jinv, *Aa, *Ba;
    double *JG; /* n x n: J^-1 G1 (zero without a spinning rotor) */
    double *Aw; /* na x na: Aa with the gyroscopic term at a speed (scratch) */
    StepMap maps[MAP_CACHE];
    MapRing ring; /* the step sizes of maps[] */
    /* evolving */
    double time, t; /* the core's time, the state's time */
    double *q, *v, *d;
    double *inp; /* 5n */
    double end_t, *end_F; /* 2n: F, dF at the end of the last step (left limit) */
    double start_t, *start_F; /* 2n: right limits there */
    unsigned bad_input; /* bit k: input k set non-finite and not since cleared */
    int bad_state;
    /* plain coupling (coupling 0) with the soil the FMU was built with: the declared step
     * (peaks within 1 %) and the stable step of Jacobi exchange [s], 0 if not known */
    double step_declared, step_stable;
    int warned_declared;
    /* scratch */
    double *X, *y;
    size_t nX;
};

/* ------------------------------------------------------------------ reading */
/* ------------------------------------------------------------------ profile */
static int segment(const Model *m, double t, int left)
{
    /* left: the segment ending at a breakpoint within TIME_TOL; else the one starting */
    int k = 0;
    size_t i;
    for (i = 1; i < m->nprof; i++) {
        if (left ? (m->prof_t[i] < t - TIME_TOL) : (m->prof_t[i] <= t + TIME_TOL)) k = (int)i;
    }
    return k;
}

static void speed_state(const Model *m, double t, int left, double *w, double *b, double *psi)
{
    const int k = segment(m, t, left);
    const double tau = t - m->prof_t[k], bk = m->prof_b[k], w0 = m->prof_w[k];
    *w = w0 + bk * tau;
    *b = bk;
    *psi = m->prof_psi[k] + w0 * tau + 0.5 * bk * tau * tau;
}

static int is_breakpoint(const Model *m, double t)
{
    size_t i;
    for (i = 1; i < m->nprof; i++)
        if (m->prof_t[i] >= t - TIME_TOL && m->prof_t[i] <= t + TIME_TOL) return 1;
    return 0;
}

/* rotor force F and rate dF on the DOFs at t (left limit of beta at a breakpoint) */
static void rotor_node(const Model *m, double t, int left, double *F, double *dF)
{
    double w, b, psi, s, c, w2, fu, fw, dfu, dfw;
    size_t i;
    speed_state(m, t, left, &w, &b, &psi);
    s = sin(psi);
    c = cos(psi);
    w2 = w * w;
    fu = m->me * (b * s + w2 * c);
    fw = m->me * (b * c - w2 * s);
    dfu = m->me * (3 * b * w * c - w2 * w * s);
    dfw = m->me * (-3 * b * w * s - w2 * w * c);
    for (i = 0; i < m->n; i++) {
        F[i] = fu * m->gh[i] + fw * m->gv[i] - m->Jp * b * m->ga[i];
        dF[i] = dfu * m->gh[i] + dfw * m->gv[i];
    }
}

/* The speed [rad/s] at which a step from t of h holds the gyroscopic matrix: the mid
 * speed, rounded to a multiple of GYRO_DOMEGA where the speed changes (0 without spin). */
static double gyro_speed(const Model *m, double t, double h)
{
    double w, b, psi;
    if (m->Jp == 0.0) return 0.0;
    speed_state(m, t + 0.5 * h, 0, &w, &b, &psi);
    return b == 0.0 ? w : GYRO_DOMEGA * floor(w / GYRO_DOMEGA + 0.5);
}

/* ------------------------------------------------------------------ building */
static void free_map(StepMap *s)
{
    free(s->M0); free(s->M1);
    s->M0 = s->M1 = NULL;
}

static void clear_maps(Model *m)
{
    size_t i;
    for (i = 0; i < MAP_CACHE; i++) free_map(&m->maps[i]);
    map_ring_clear(&m->ring);
}

/* Cholesky of the symmetric n x n A (n <= NFULL_MAX): 0 if positive definite, else -1 */
static int positive_definite(size_t n, const double *A)
{
    double L[NFULL_MAX * NFULL_MAX] = {0};
    size_t i, j, k;
    for (i = 0; i < n; i++) {
        for (j = 0; j <= i; j++) {
            double s = A[i * n + j];
            for (k = 0; k < j; k++) s -= L[i * n + k] * L[j * n + k];
            if (i == j) {
                if (!(s > 0)) return -1;
                L[i * n + i] = sqrt(s);
            } else {
                L[i * n + j] = s / L[j * n + j];
            }
        }
    }
    return 0;
}

/* The planar platform's full 3 x 3 inertia and force directions (eq. 19-24). */
static int planar_platform(const Model *m, double *full, double *gh, double *gv, char *msg)
{
    const double *p = m->par;
    const int pos[5] = {PLATFORM_PAR_M_R, PLATFORM_PAR_M_F, PLATFORM_PAR_J_R, PLATFORM_PAR_J_F, -1};
    const int nonneg[4] = {PLATFORM_PAR_E_R, PLATFORM_PAR_H_F, PLATFORM_PAR_H_R, -1};
    double mt, St, Jt;
    size_t i;
    for (i = 0; pos[i] >= 0; i++) {
        if (!(p[pos[i]] > 0)) {
            snprintf(msg, MODEL_MSG, "invalid parameters: platform parameter %s = %g must be "
                     "positive", m->par_names[pos[i]], p[pos[i]]);
            return -1;
        }
    }
    for (i = 0; nonneg[i] >= 0; i++) {
        if (p[nonneg[i]] < 0) {
            snprintf(msg, MODEL_MSG, "invalid parameters: platform parameter %s = %g must not "
                     "be negative", m->par_names[nonneg[i]], p[nonneg[i]]);
            return -1;
        }
    }
    mt = p[PLATFORM_PAR_M_R] + p[PLATFORM_PAR_M_F];
    St = p[PLATFORM_PAR_M_R] * p[PLATFORM_PAR_H_R] + p[PLATFORM_PAR_M_F] * p[PLATFORM_PAR_H_F] / 2;
    Jt = p[PLATFORM_PAR_J_R] + p[PLATFORM_PAR_J_F];
    memset(full, 0, 9 * sizeof(double));
    full[0] = mt; full[4] = mt; full[5] = full[7] = St; full[8] = Jt;
    gh[0] = 0.0; gh[1] = 1.0; gh[2] = p[PLATFORM_PAR_H_R];
    gv[0] = 1.0; gv[1] = 0.0; gv[2] = 0.0;
    return 0;
}

/* Add a rigid body's 6 x 6 mass matrix about B to full (mass mb, centre c, inertia I about
 * the centre as xx, xy, xz, yy, yz, zz) */
static void add_body(double *full, double mb, const double *c, const double *I6)
{
    const double I[9] = {I6[0], I6[1], I6[2], I6[1], I6[3], I6[4], I6[2], I6[4], I6[5]};
    const double C[9] = {0, -c[2], c[1], c[2], 0, -c[0], -c[1], c[0], 0}; /* [c]x */
    const double cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    size_t i, j;
    for (i = 0; i < 3; i++) {
        full[i * 6 + i] += mb;
        for (j = 0; j < 3; j++) {
            full[i * 6 + 3 + j] -= mb * C[i * 3 + j];
            full[(3 + i) * 6 + j] += mb * C[i * 3 + j];
            full[(3 + i) * 6 + 3 + j] += I[i * 3 + j] + mb * ((i == j ? cc : 0.0) - c[i] * c[j]);
        }
    }
}

static void cross(const double *a, const double *b, double *out)
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* The six-DOF platform's full 6 x 6 mass matrix, force directions and G1 (header). */
static int six_dof_platform(const Model *m, double *full, double *gh, double *gv, double *ga,
                            double *G1, char *msg)
{
    const double *p = m->par;
    const int pos[4] = {PLATFORM6_PAR_M_F, PLATFORM6_PAR_M_R, PLATFORM6_PAR_E_R, -1};
    const double *cf = p + PLATFORM6_PAR_C_F_X, *r = p + PLATFORM6_PAR_R_X;
    const double a[3] = {p[PLATFORM6_PAR_A_X], p[PLATFORM6_PAR_A_Y], 0.0}, ez[3] = {0, 0, 1};
    double e1[3], t[3], I[9];
    size_t i, b;
    for (i = 0; pos[i] >= 0; i++) {
        if (!(p[pos[i]] > 0)) {
            snprintf(msg, MODEL_MSG, "invalid parameters: platform parameter %s = %g must be "
                     "positive", m->par_names[pos[i]], p[pos[i]]);
            return -1;
        }
    }
    if (p[PLATFORM6_PAR_J_P] < 0) {
        snprintf(msg, MODEL_MSG, "invalid parameters: platform parameter J_p = %g must not be "
                 "negative", p[PLATFORM6_PAR_J_P]);
        return -1;
    }
    if (fabs(a[0] * a[0] + a[1] * a[1] - 1.0) > 2e-9) {
        snprintf(msg, MODEL_MSG, "invalid parameters: the rotor axis (a_x, a_y) = (%g, %g) must "
                 "be a unit vector (a_x^2 + a_y^2 = 1)", a[0], a[1]);
        return -1;
    }
    for (b = 0; b < 2; b++) {
        const double *I6 = p + (b == 0 ? PLATFORM6_PAR_I_F_XX : PLATFORM6_PAR_I_R_XX);
        const double Ib[9] = {I6[0], I6[1], I6[2], I6[1], I6[3], I6[4], I6[2], I6[4], I6[5]};
        if (positive_definite(3, Ib) != 0) {
            snprintf(msg, MODEL_MSG, "invalid parameters: the %s inertia %s_xx .. %s_zz is not "
                     "positive definite", b == 0 ? "foundation" : "rotor",
                     b == 0 ? "I_f" : "I_r", b == 0 ? "I_f" : "I_r");
            return -1;
        }
    }
    memset(full, 0, 36 * sizeof(double));
    add_body(full, p[PLATFORM6_PAR_M_F], cf, p + PLATFORM6_PAR_I_F_XX);
    add_body(full, p[PLATFORM6_PAR_M_R], r, p + PLATFORM6_PAR_I_R_XX);
    cross(a, ez, e1);
    for (i = 0; i < 3; i++) {
        gh[i] = e1[i];
        gv[i] = ez[i];
        ga[i] = 0.0;
        ga[3 + i] = a[i];
    }
    cross(r, e1, t);
    for (i = 0; i < 3; i++) gh[3 + i] = t[i];
    cross(r, ez, t);
    for (i = 0; i < 3; i++) gv[3 + i] = t[i];
    /* G1 rotational block: -J_p [a]x */
    I[0] = 0; I[1] = -a[2]; I[2] = a[1]; I[3] = a[2]; I[4] = 0; I[5] = -a[0];
    I[6] = -a[1]; I[7] = a[0]; I[8] = 0;
    memset(G1, 0, 36 * sizeof(double));
    for (i = 0; i < 3; i++)
        for (b = 0; b < 3; b++) G1[(3 + i) * 6 + 3 + b] = -p[PLATFORM6_PAR_J_P] * I[i * 3 + b];
    return 0;
}

/* Check the parameters; J, the augmented system and the profile from them. */
static int rebuild(Model *m, char *msg)
{
    const size_t n = m->n, na = 5 * n, nf = m->six ? 6 : 3;
    const double *p = m->par;
    double full[36], G1f[36] = {0}, ghf[6] = {0}, gvf[6] = {0}, gaf[6] = {0};
    double J[36], G1[36], *Jc, *I;
    size_t i, j, piv[6];
    for (i = 0; i < m->npar; i++) {
        if (!isfinite(p[i])) {
            snprintf(msg, MODEL_MSG, "invalid parameters: %s = %g must be a finite number",
                     m->par_names[i], p[i]);
            return -1;
        }
    }
    for (i = 0; i < 3 * n * 3 * n; i++) {
        if (!isfinite(m->SJ[i]) || (i < n * n && !(isfinite(m->K_if[i]) && isfinite(m->C_if[i])))) {
            snprintf(msg, MODEL_MSG, "invalid parameters: K_if, C_if and SJ must be finite");
            return -1;
        }
    }
    if (m->six ? six_dof_platform(m, full, ghf, gvf, gaf, G1f, msg) != 0
               : planar_platform(m, full, ghf, gvf, msg) != 0)
        return -1;
    if (!(PROF(m, PROF_MAX_SUBSTEP) > 0)) {
        snprintf(msg, MODEL_MSG, "invalid parameters: max_substep = %g s must be positive",
                 PROF(m, PROF_MAX_SUBSTEP));
        return -1;
    }
    if (m->coupling != 0 && m->coupling != 1) {
        snprintf(msg, MODEL_MSG, "invalid parameters: coupling = %d must be 0 or 1", m->coupling);
        return -1;
    }
    /* profile */
    if (m->profile == 0) {
        if (!(PROF(m, PROF_BETA0) > 0 && PROF(m, PROF_T_E) > 0)) {
            snprintf(msg, MODEL_MSG, "invalid parameters: beta0 = %g and t_E = %g must be positive",
                     PROF(m, PROF_BETA0), PROF(m, PROF_T_E));
            return -1;
        }
        m->nprof = 2;
        m->prof_t[0] = 0.0; m->prof_t[1] = PROF(m, PROF_T_E);
        m->prof_w[0] = 0.0; m->prof_w[1] = PROF(m, PROF_BETA0) * PROF(m, PROF_T_E);
    } else if (m->profile == 1) {
        const double w0 = PROF(m, PROF_OMEGA0), b0 = PROF(m, PROF_BETA0), th = PROF(m, PROF_T_HOLD);
        double t_stop;
        if (!(w0 > 0 && b0 > 0 && th >= 0)) {
            snprintf(msg, MODEL_MSG, "invalid parameters: omega0 = %g and beta0 = %g must be "
                     "positive, t_hold = %g >= 0", w0, b0, th);
            return -1;
        }
        t_stop = th + w0 / b0;
        if (th > 0) {
            m->nprof = 3;
            m->prof_t[0] = 0.0; m->prof_t[1] = th; m->prof_t[2] = t_stop;
            m->prof_w[0] = w0; m->prof_w[1] = w0; m->prof_w[2] = 0.0;
        } else {
            m->nprof = 2;
            m->prof_t[0] = 0.0; m->prof_t[1] = t_stop;
            m->prof_w[0] = w0; m->prof_w[1] = 0.0;
        }
    } else if (m->profile == 2) {
        m->nprof = 1;
        m->prof_t[0] = 0.0;
        m->prof_w[0] = PROF(m, PROF_OMEGA0);
    } else {
        snprintf(msg, MODEL_MSG, "invalid parameters: profile = %d must be 0, 1 or 2", m->profile);
        return -1;
    }
    m->prof_psi[0] = 0.0;
    for (i = 0; i + 1 < m->nprof; i++) {
        const double dt = m->prof_t[i + 1] - m->prof_t[i];
        m->prof_b[i] = (m->prof_w[i + 1] - m->prof_w[i]) / dt;
        m->prof_psi[i + 1] = m->prof_psi[i] + (m->prof_w[i] * dt + 0.5 * m->prof_b[i] * (dt * dt));
    }
    m->prof_b[m->nprof - 1] = 0.0;
    /* the DOFs' inertia, directions and gyroscopic matrix */
    for (i = 0; i < n; i++) {
        m->gh[i] = ghf[m->code[i]];
        m->gv[i] = gvf[m->code[i]];
        m->ga[i] = gaf[m->code[i]];
        for (j = 0; j < n; j++) {
            const size_t ci = (size_t)m->code[i], cj = (size_t)m->code[j];
            J[i * n + j] = full[ci * nf + cj];
            G1[i * n + j] = G1f[ci * 6 + cj];
        }
    }
    if (positive_definite(n, J) != 0) {
        if (m->six)
            snprintf(msg, MODEL_MSG, "invalid parameters: the platform's mass matrix on its "
                     "DOFs is not positive definite");
        else
            snprintf(msg, MODEL_MSG, "invalid parameters: the platform inertia is not positive "
                     "definite (J_t = %g kg m^2 is too small for S_t = %g kg m); check J_r and "
                     "J_f, which are referred to the foundation base", full[8], full[5]);
        return -1;
    }
    Jc = (double *)malloc(n * n * sizeof(double));
    I = (double *)calloc(n * n, sizeof(double));
    if (!Jc || !I) {
        free(Jc); free(I);
        snprintf(msg, MODEL_MSG, "out of memory");
        return -1;
    }
    memcpy(Jc, J, n * n * sizeof(double));
    for (i = 0; i < n; i++) I[i * n + i] = 1.0;
    la_solve(n, n, Jc, I, piv);
    memcpy(m->Jinv, I, n * n * sizeof(double));
    free(Jc); free(I);
    /* augmented [q, v, s1, s2, s3]: s1' = v, s(k+1)' = s(k) */
    memset(m->Aa, 0, na * na * sizeof(double));
    memset(m->Ba, 0, na * n * sizeof(double));
    for (i = 0; i < n; i++) {
        m->Aa[i * na + n + i] = 1.0;
        m->Aa[(2 * n + i) * na + n + i] = 1.0;
        m->Aa[(3 * n + i) * na + 2 * n + i] = 1.0;
        m->Aa[(4 * n + i) * na + 3 * n + i] = 1.0;
        for (j = 0; j < n; j++) {
            double sk = 0.0, sc = 0.0, sg = 0.0;
            size_t l;
            for (l = 0; l < n; l++) {
                sk += m->Jinv[i * n + l] * m->K_if[l * n + j];
                sc += m->Jinv[i * n + l] * m->C_if[l * n + j];
                sg += m->Jinv[i * n + l] * G1[l * n + j];
            }
            m->Aa[(n + i) * na + j] = -sk;
            m->Aa[(n + i) * na + n + j] = -sc;
            m->JG[i * n + j] = sg;
            m->Ba[(n + i) * n + j] = m->Jinv[i * n + j];
        }
    }
    m->me = p[m->six ? PLATFORM6_PAR_M_R : PLATFORM_PAR_M_R] *
            p[m->six ? PLATFORM6_PAR_E_R : PLATFORM_PAR_E_R];
    m->Jp = m->six ? p[PLATFORM6_PAR_J_P] : 0.0;
    clear_maps(m);
    m->start_t = NAN;
    m->end_t = NAN;
    m->dirty = 0;
    return 0;
}

/* Phi = e^(A h) (na x na) and G_k (na x n, k = 0..3), polynomial input maps: the force
 * f(tau) = sum_k f_k tau^k / k! drives v' through Ba (vl_chain_map); A is Aa, or Aw */
static int input_maps(const Model *m, const double *A, double h, double *Phi, double *G)
{
    const size_t n = m->n, na = 5 * n, ni = 4 * n;
    double *Gz = (double *)calloc(na * ni, sizeof(double));
    double *Gam = (double *)malloc(na * ni * sizeof(double));
    size_t i, j, k;
    int rc = -1;
    if (Gz && Gam) {
        for (i = 0; i < na; i++)
            for (j = 0; j < n; j++) Gz[i * ni + j] = m->Ba[i * n + j];
        rc = vl_chain_map(na, n, 4, A, Gz, h, Phi, Gam);
    }
    if (rc == 0)
        for (i = 0; i < na; i++)
            for (k = 0; k < 4; k++)
                for (j = 0; j < n; j++) G[(k * na + i) * n + j] = Gam[i * ni + k * n + j];
    free(Gz); free(Gam);
    return rc;
}

static int inverse(size_t n, const double *A, double *Ainv)
{
    double *T = (double *)malloc(n * n * sizeof(double));
    size_t *piv = (size_t *)malloc(n * sizeof(size_t)), i;
    int rc;
    if (!T || !piv) {
        free(T); free(piv);
        return -1;
    }
    memcpy(T, A, n * n * sizeof(double));
    memset(Ainv, 0, n * n * sizeof(double));
    for (i = 0; i < n; i++) Ainv[i * n + i] = 1.0;
    rc = la_solve(n, n, T, Ainv, piv);
    free(T); free(piv);
    return rc;
}

/* The maps of a step h with the gyroscopic matrix at the speed w (gyro_speed) */
static const StepMap *step_map(Model *m, double h, double w)
{
    const size_t n = m->n, na = 5 * n, ne = 3 * n;
    StepMap *s;
    size_t i, j, l, b, k, nb, c0, c1;
    double hs, *Phi_s = NULL, *G_s = NULL, *W = NULL, *P = NULL, *T = NULL, *base = NULL;
    double *G = NULL, *Phi = NULL, Hm[9], Hi[9], *Hinv = NULL, *A1 = NULL, *A2 = NULL;
    double *Minv = NULL, *mu_map = NULL, *e_map = NULL, *SJH = NULL;
    const double fact[6] = {1.0, 1.0, 2.0, 6.0, 24.0, 120.0};
    double ay0, ady0, ay1, ady1, by0, bdy0, by1, bdy1;
    size_t slot;
    int ok = 0, found;
    slot = map_ring_slot(&m->ring, h, w, &found);
    s = &m->maps[slot];
    if (found) return s;
    free_map(s);
    /* at most MAX_SUBSTEPS: model_do_step refuses more before it asks for the map */
    k = (size_t)ceil(h / PROF(m, PROF_MAX_SUBSTEP) - 1e-9);
    if (k < 1) k = 1;
    hs = h / (double)k;
    nb = 2 * n + 4 * k * n; /* columns of base: [q; v; Fs; dFs; Fe; dFe] */
    c0 = nb + 2 * n;
    c1 = nb + ne;
    Phi_s = (double *)malloc(na * na * sizeof(double));
    G_s = (double *)malloc(4 * na * n * sizeof(double));
    W = (double *)malloc(4 * na * n * sizeof(double)); /* Hermite weights W0..W3 */
    P = (double *)calloc(na * na, sizeof(double));
    T = (double *)malloc(na * (na > n ? na : n) * sizeof(double));
    base = (double *)calloc(na * nb, sizeof(double));
    G = (double *)malloc(4 * na * n * sizeof(double));
    Phi = (double *)malloc(na * na * sizeof(double));
    Hinv = (double *)calloc(ne * ne, sizeof(double));
    A1 = (double *)calloc(ne * ne, sizeof(double));
    A2 = (double *)calloc(ne * ne, sizeof(double));
    Minv = (double *)malloc(ne * ne * sizeof(double));
    mu_map = (double *)calloc(ne * c1, sizeof(double));
    e_map = (double *)calloc(ne * c1, sizeof(double));
    SJH = (double *)calloc(ne * ne, sizeof(double));
    s->M0 = (double *)calloc((2 * n + ne) * c0, sizeof(double));
    s->M1 = (double *)calloc((2 * n + ne) * c1, sizeof(double));
    if (!Phi_s || !G_s || !W || !P || !T || !base || !G || !Phi || !Hinv || !A1 || !A2 ||
        !Minv || !mu_map || !e_map || !SJH || !s->M0 || !s->M1)
        goto done;
    /* Aw = Aa with -w J^-1 G1 in the velocity rows' velocity columns */
    memcpy(m->Aw, m->Aa, na * na * sizeof(double));
    if (w != 0.0)
        for (i = 0; i < n; i++)
            for (j = 0; j < n; j++) m->Aw[(n + i) * na + n + j] -= w * m->JG[i * n + j];
    if (input_maps(m, m->Aw, hs, Phi_s, G_s) != 0 || input_maps(m, m->Aw, h, Phi, G) != 0)
        goto done;
    /* Hermite weights of (y0, dy0, y1, dy1) on the substep */
    ay0 = 12 / (hs * hs * hs); ady0 = 6 / (hs * hs); ay1 = -12 / (hs * hs * hs);
    ady1 = 6 / (hs * hs);
    by0 = -ay0 * hs / 2; bdy0 = -1 / hs - ady0 * hs / 2; by1 = -ay1 * hs / 2;
    bdy1 = 1 / hs - ady1 * hs / 2;
    for (i = 0; i < na * n; i++) {
        const double g0 = G_s[i], g1 = G_s[na * n + i], g2 = G_s[2 * na * n + i],
                     g3 = G_s[3 * na * n + i];
        W[i] = g0 + by0 * g2 + ay0 * g3;
        W[na * n + i] = g1 + bdy0 * g2 + ady0 * g3;
        W[2 * na * n + i] = by1 * g2 + ay1 * g3;
        W[3 * na * n + i] = bdy1 * g2 + ady1 * g3;
    }
    /* compose the substeps: substep i's data propagate through Phi_s^(k-1-i) */
    for (i = 0; i < na; i++) P[i * na + i] = 1.0;
    for (l = k; l-- > 0;) {
        for (b = 0; b < 4; b++) {
            la_matmul(na, na, n, P, W + b * na * n, T);
            for (i = 0; i < na; i++)
                for (j = 0; j < n; j++) base[i * nb + 2 * n + (b * k + l) * n + j] = T[i * n + j];
        }
        {
            double *PP = (double *)malloc(na * na * sizeof(double));
            if (!PP) goto done;
            la_matmul(na, na, na, P, Phi_s, PP);
            memcpy(P, PP, na * na * sizeof(double));
            free(PP);
        }
    }
    for (i = 0; i < na; i++)
        for (j = 0; j < 2 * n; j++) base[i * nb + j] = P[i * na + j];
    /* Hinv = kron(inv(H), I_n), H[a][b] = h^(a+b+1) / (a+b+1)! */
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            double pw = 1.0;
            for (l = 0; l < i + j + 1; l++) pw *= h;
            Hm[i * 3 + j] = pw / fact[i + j + 1];
        }
    if (inverse(3, Hm, Hi) != 0) goto done;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            for (l = 0; l < n; l++) Hinv[(i * n + l) * ne + j * n + l] = Hi[i * 3 + j];
    /* coupling 0: aug0 = [base, -G0, -G1]; M0 = [aug0[:2n]; Hinv aug0[2n:]] */
    {
        double *aug0 = (double *)calloc(na * c0, sizeof(double));
        if (!aug0) goto done;
        for (i = 0; i < na; i++) {
            for (j = 0; j < nb; j++) aug0[i * c0 + j] = base[i * nb + j];
            for (j = 0; j < n; j++) {
                aug0[i * c0 + nb + j] = -G[i * n + j];
                aug0[i * c0 + nb + n + j] = -G[(na + i) * n + j];
            }
        }
        memcpy(s->M0, aug0, 2 * n * c0 * sizeof(double));
        la_matmul(ne, ne, c0, Hinv, aug0 + 2 * n * c0, s->M0 + 2 * n * c0);
        free(aug0);
    }
    /* coupling 1: Ge = [G0 G1 G2] (na x 3n); Gmu = Ge[2n:] */
    {
        double *Ge = (double *)malloc(na * ne * sizeof(double));
        double *rhs = (double *)calloc(ne * c1, sizeof(double));
        double *zm = (double *)malloc(2 * n * c1 * sizeof(double));
        if (!Ge || !rhs || !zm) {
            free(Ge); free(rhs); free(zm);
            goto done;
        }
        for (i = 0; i < na; i++)
            for (b = 0; b < 3; b++)
                for (j = 0; j < n; j++) Ge[i * ne + b * n + j] = G[(b * na + i) * n + j];
        /* Minv = inv(I + (Gmu SJ) Hinv) */
        la_matmul(ne, ne, ne, Ge + 2 * n * ne, m->SJ, A1);
        la_matmul(ne, ne, ne, A1, Hinv, A2);
        for (i = 0; i < ne; i++) A2[i * ne + i] += 1.0;
        if (inverse(ne, A2, Minv) != 0) {
            free(Ge); free(rhs); free(zm);
            goto done;
        }
        /* mu_map = Minv [base[2n:], -Gmu] */
        for (i = 0; i < ne; i++) {
            for (j = 0; j < nb; j++) rhs[i * c1 + j] = base[(2 * n + i) * nb + j];
            for (j = 0; j < ne; j++) rhs[i * c1 + nb + j] = -Ge[(2 * n + i) * ne + j];
        }
        la_matmul(ne, ne, c1, Minv, rhs, mu_map);
        /* e_map = [0, I] + (SJ Hinv) mu_map */
        la_matmul(ne, ne, ne, m->SJ, Hinv, SJH);
        la_matmul(ne, ne, c1, SJH, mu_map, e_map);
        for (i = 0; i < ne; i++) e_map[i * c1 + nb + i] += 1.0;
        /* z_map = base[:2n] X_e - Ge[:2n] e_map */
        la_matmul(2 * n, ne, c1, Ge, e_map, zm);
        for (i = 0; i < 2 * n; i++)
            for (j = 0; j < c1; j++)
                s->M1[i * c1 + j] = (j < nb ? base[i * nb + j] : 0.0) - zm[i * c1 + j];
        la_matmul(ne, ne, c1, Hinv, mu_map, s->M1 + 2 * n * c1);
        free(Ge); free(rhs); free(zm);
    }
    map_ring_set(&m->ring, slot, h, w);
    s->k = k;
    s->hs = hs;
    ok = 1;
done:
    free(Phi_s); free(G_s); free(W); free(P); free(T); free(base); free(G); free(Phi);
    free(Hinv); free(A1); free(A2); free(Minv); free(mu_map); free(e_map); free(SJH);
    if (!ok) {
        free_map(s);
        return NULL;
    }
    return s;
}

/* ------------------------------------------------------------------ life cycle */
void model_free(Model *m)
{
    if (!m) return;
    clear_maps(m);
    free(m->K_if); free(m->C_if); free(m->SJ); free(m->Jinv); free(m->Aa); free(m->Aw);
    free(m->JG); free(m->Ba);
    free(m->q); free(m->v); free(m->d); free(m->inp); free(m->end_F); free(m->start_F);
    free(m->X); free(m->y);
    free(m);
}

void model_reset(Model *m)
{
    const size_t n = m->n;
    memset(m->q, 0, n * sizeof(double));
    memset(m->v, 0, n * sizeof(double));
    memset(m->d, 0, 3 * n * sizeof(double));
    memset(m->inp, 0, 5 * n * sizeof(double));
    m->t = m->time = 0.0;
    m->end_t = m->start_t = NAN;
    m->bad_input = 0u;
    m->bad_state = 0;
}

Model *model_load(const char *dir, char *msg)
{
    char path[4096], *text, *p, *t;
    Model *m;
    size_t n = 0, i;
    if (snprintf(path, sizeof path, "%s/platform.dat", dir) >= (int)sizeof path) {
        snprintf(msg, MODEL_MSG, "the resource path is too long");
        return NULL;
    }
    text = res_read_file(path, msg);
    if (!text) return NULL;
    m = (Model *)calloc(1, sizeof(Model));
    if (!m) {
        free(text);
        snprintf(msg, MODEL_MSG, "out of memory");
        return NULL;
    }
    p = text;
    t = res_token(&p);
    if (!t || strcmp(t, "ssi-platform-model") != 0 || !(t = res_token(&p)) || strcmp(t, "1") != 0) {
        snprintf(msg, MODEL_MSG, "platform.dat: not a platform resource (version 1)");
        goto fail;
    }
    m->profile = 0;
    m->coupling = 0;
    while ((t = res_token(&p)) != NULL) {
        char *val = NULL, *end;
        if (strcmp(t, "end") == 0) break;
        if (strcmp(t, "dofs") == 0) {
            static const char *const planar[3] = {"w", "u", "phi"};
            static const char *const six[6] = {"ux", "uy", "uz", "rx", "ry", "rz"};
            int kind = -1; /* 0 planar, 1 six DOFs */
            if (n > 0) {
                snprintf(msg, MODEL_MSG, "platform.dat: 'dofs' given twice");
                goto fail;
            }
            while ((val = res_token(&p)) != NULL && strcmp(val, ";") != 0) {
                int code = -1, k;
                for (k = 0; k < 3; k++)
                    if (strcmp(val, planar[k]) == 0 && kind != 1) code = k, kind = 0;
                for (k = 0; k < 6 && code < 0; k++)
                    if (strcmp(val, six[k]) == 0 && kind != 0) code = k, kind = 1;
                if (code < 0 || n >= (kind == 1 ? 6u : 3u)) {
                    snprintf(msg, MODEL_MSG, "platform.dat: DOF '%.40s' unknown, repeated or "
                             "mixed (w, u, phi; or ux, uy, uz, rx, ry, rz)", val);
                    goto fail;
                }
                for (i = 0; i < n; i++)
                    if (m->code[i] >= code) {
                        snprintf(msg, MODEL_MSG, "platform.dat: the DOFs must be listed once "
                                 "each, in their order");
                        goto fail;
                    }
                m->code[n++] = code;
            }
            m->six = kind == 1;
            m->npar = m->six ? PLATFORM6_PAR_COUNT : PLATFORM_PAR_COUNT;
            m->par_names = m->six ? PLATFORM6_PAR_NAMES : PLATFORM_PAR_NAMES;
            PROF(m, PROF_MAX_SUBSTEP) = 1e-3;
            continue;
        }
        val = res_token(&p);
        if (!val) {
            snprintf(msg, MODEL_MSG, "platform.dat: no value for '%.40s'", t);
            goto fail;
        }
        if (strcmp(t, "declared_step") == 0 || strcmp(t, "stable_step") == 0) {
            double v = 0.0;
            if (res_number(val, &v) != 0 || !(v > 0.0) || !isfinite(v)) {
                snprintf(msg, MODEL_MSG, "platform.dat: %.40s = '%.40s' must be a positive "
                         "number [s]", t, val);
                goto fail;
            }
            if (t[0] == 'd') m->step_declared = v;
            else m->step_stable = v;
        } else if (strcmp(t, "guid") == 0) {
            if (strlen(val) >= sizeof m->guid) {
                snprintf(msg, MODEL_MSG, "platform.dat: the guid is longer than %lu "
                         "characters", (unsigned long)sizeof m->guid - 1);
                goto fail;
            }
            strcpy(m->guid, val);
        } else if (strcmp(t, "profile") == 0 || strcmp(t, "coupling") == 0) {
            long v = strtol(val, &end, 10);
            if (*end) {
                snprintf(msg, MODEL_MSG, "platform.dat: %.40s = '%.40s' is not an integer", t, val);
                goto fail;
            }
            if (t[0] == 'p') m->profile = (int)v;
            else m->coupling = (int)v;
        } else {
            double v = 0.0;
            if (n == 0) {
                snprintf(msg, MODEL_MSG, "platform.dat: 'dofs ... ;' must come before the "
                         "parameters");
                goto fail;
            }
            for (i = 0; i < m->npar; i++)
                if (strcmp(t, m->par_names[i]) == 0) break;
            if (i == m->npar || res_number(val, &v) != 0) {
                snprintf(msg, MODEL_MSG, "platform.dat: bad entry '%.40s %.40s'", t, val);
                goto fail;
            }
            m->par[i] = v;
        }
    }
    if (n == 0 || !m->guid[0]) {
        snprintf(msg, MODEL_MSG, "platform.dat: needs 'guid' and 'dofs ... ;'");
        goto fail;
    }
    free(text);
    text = NULL;
    m->n = n;
    if (m->six) platform6_offsets(n, 0, m->off);
    else platform_offsets(n, 0, m->off);
    m->K_if = (double *)calloc(n * n, sizeof(double));
    m->C_if = (double *)calloc(n * n, sizeof(double));
    m->SJ = (double *)calloc(9 * n * n, sizeof(double));
    m->Jinv = (double *)calloc(n * n, sizeof(double));
    m->Aa = (double *)calloc(25 * n * n, sizeof(double));
    m->Aw = (double *)calloc(25 * n * n, sizeof(double));
    m->JG = (double *)calloc(n * n, sizeof(double));
    m->Ba = (double *)calloc(5 * n * n, sizeof(double));
    m->q = (double *)calloc(n, sizeof(double));
    m->v = (double *)calloc(n, sizeof(double));
    m->d = (double *)calloc(3 * n, sizeof(double));
    m->inp = (double *)calloc(5 * n, sizeof(double));
    m->end_F = (double *)calloc(2 * n, sizeof(double));
    m->start_F = (double *)calloc(2 * n, sizeof(double));
    m->y = (double *)calloc(5 * n, sizeof(double));
    if (!m->K_if || !m->C_if || !m->SJ || !m->Jinv || !m->Aa || !m->Aw || !m->JG || !m->Ba ||
        !m->q || !m->v ||
        !m->d || !m->inp || !m->end_F || !m->start_F || !m->y) {
        snprintf(msg, MODEL_MSG, "out of memory");
        goto fail;
    }
    map_ring_clear(&m->ring);
    m->end_t = m->start_t = NAN;
    m->dirty = 1;
    return m;
fail:
    free(text);
    model_free(m);
    return NULL;
}

const char *model_guid(const Model *m) { return m->guid; }

const char *model_info(const Model *m) { (void)m; return NULL; }

/* the first value references of the blocks of platform_config.h */
#define VR_KIF(m) ((m)->off[PLATFORM_K_IF])
#define VR_CIF(m) ((m)->off[PLATFORM_C_IF])
#define VR_SJ(m) ((m)->off[PLATFORM_SJ])
#define VR_IN(m) ((m)->off[PLATFORM_F])
#define VR_OUT(m) ((m)->off[PLATFORM_Q])
#define VR_ROTOR(m) ((m)->off[PLATFORM_OMEGA_R])
#define VR_DER(m) ((m)->off[PLATFORM_DER_Q])
#define VR_INT(m) ((m)->off[PLATFORM_PROFILE])

unsigned model_num_variables(const Model *m) { return m->off[PLATFORM_NBLOCKS]; }

void model_set_time(Model *m, double t) { m->time = t; }

int model_exit_initialization(Model *m, char *msg)
{
    if (m->dirty && rebuild(m, msg) != 0) return -1;
    m->t = m->time;
    return 0;
}

/* ------------------------------------------------------------------ values */
void model_get_derivatives(Model *m, double *dx)
{
    const size_t n = m->n;
    double F[NFULL_MAX], dF[NFULL_MAX], r[NFULL_MAX], w = 0.0, b, psi;
    size_t i, j;
    char msg[MODEL_MSG];
    if (m->dirty && rebuild(m, msg) != 0) {
        memset(dx, 0, 2 * n * sizeof(double));
        return;
    }
    rotor_node(m, m->time, 0, F, dF);
    if (m->Jp != 0.0) speed_state(m, m->time, 0, &w, &b, &psi);
    for (i = 0; i < n; i++) {
        double s = F[i] - m->inp[i];
        for (j = 0; j < n; j++) s -= m->K_if[i * n + j] * m->q[j] + m->C_if[i * n + j] * m->v[j];
        r[i] = s;
    }
    for (i = 0; i < n; i++) {
        double s = 0.0;
        for (j = 0; j < n; j++) s += m->Jinv[i * n + j] * r[j] - w * m->JG[i * n + j] * m->v[j];
        dx[i] = m->v[i];
        dx[n + i] = s;
    }
}

int model_get_real(Model *m, unsigned vr, double *value, char *msg)
{
    const size_t n = m->n;
    if (vr < m->npar) *value = m->par[vr];
    else if (vr < VR_CIF(m)) *value = m->K_if[vr - VR_KIF(m)];
    else if (vr < VR_SJ(m)) *value = m->C_if[vr - VR_CIF(m)];
    else if (vr < VR_IN(m)) *value = m->SJ[vr - VR_SJ(m)];
    else if (vr < VR_OUT(m)) *value = m->inp[vr - VR_IN(m)];
    else if (vr < VR_ROTOR(m) + 2) {
        const unsigned k = vr - VR_OUT(m);
        if (k < n) *value = m->q[k];
        else if (k < 2 * n) *value = m->v[k - n];
        else if (k < 6 * n && k >= 3 * n) *value = m->d[k - 3 * n];
        else {
            double w = 0, b = 0, psi = 0, F[NFULL_MAX] = {0}, dF[NFULL_MAX] = {0};
            if (m->dirty && rebuild(m, msg) != 0) {
                *value = 0.0;
                return 0;
            }
            if (k < 3 * n) {
                if (m->end_t == m->time) *value = m->end_F[k - 2 * n];
                else {
                    rotor_node(m, m->time, 1, F, dF);
                    *value = F[k - 2 * n];
                }
            } else {
                speed_state(m, m->time, 0, &w, &b, &psi);
                *value = k == 6 * n ? w : psi;
            }
        }
    } else if (vr < VR_INT(m)) {
        double dx[2 * NFULL_MAX];
        model_get_derivatives(m, dx);
        *value = dx[vr - VR_DER(m)];
    } else {
        snprintf(msg, MODEL_MSG, "value reference %u is an Integer variable", vr);
        return -1;
    }
    return 0;
}

int model_set_real(Model *m, unsigned vr, double value, ModelPhase phase, char *msg)
{
    if (vr < VR_IN(m)) {
        const char *name = vr < m->npar ? m->par_names[vr] : vr < VR_CIF(m) ? "K_if" :
                           vr < VR_SJ(m) ? "C_if" : "SJ";
        if (phase != PHASE_INSTANTIATED && phase != PHASE_INITIALIZATION) {
            snprintf(msg, MODEL_MSG, "'%s' is a fixed parameter: it cannot be set after "
                     "initialization (value %g refused)", name, value);
            return -1;
        }
        if (!isfinite(value)) {
            snprintf(msg, MODEL_MSG, "non-finite value %g for '%s' refused", value, name);
            return -1;
        }
        if (vr < m->npar) m->par[vr] = value;
        else if (vr < VR_CIF(m)) m->K_if[vr - VR_KIF(m)] = value;
        else if (vr < VR_SJ(m)) m->C_if[vr - VR_CIF(m)] = value;
        else m->SJ[vr - VR_SJ(m)] = value;
        m->dirty = 1;
        return 0;
    }
    if (vr < VR_OUT(m)) {
        const unsigned bit = 1u << (vr - VR_IN(m));
        if (!isfinite(value)) {
            m->bad_input |= bit;
            snprintf(msg, MODEL_MSG, "non-finite value %g for input %u ignored; the next step is "
                     "refused until it is set to a finite value", value, vr);
            return -1;
        }
        m->inp[vr - VR_IN(m)] = value;
        m->bad_input &= ~bit;
        return 0;
    }
    snprintf(msg, MODEL_MSG, "value reference %u is %s and cannot be set", vr,
             vr < VR_DER(m) ? "an output" : vr < VR_INT(m) ? "a derivative" : "an Integer variable");
    return -1;
}

int model_get_integer(Model *m, unsigned vr, int *value, char *msg)
{
    if (vr == VR_INT(m)) *value = m->profile;
    else if (vr == VR_INT(m) + 1) *value = m->coupling;
    else {
        snprintf(msg, MODEL_MSG, "value reference %u is not an Integer variable", vr);
        return -1;
    }
    return 0;
}

int model_set_integer(Model *m, unsigned vr, int value, ModelPhase phase, char *msg)
{
    if (vr != VR_INT(m) && vr != VR_INT(m) + 1) {
        snprintf(msg, MODEL_MSG, "value reference %u is not an Integer variable", vr);
        return -1;
    }
    if (phase != PHASE_INSTANTIATED && phase != PHASE_INITIALIZATION) {
        snprintf(msg, MODEL_MSG, "'%s' is a fixed parameter: it cannot be set after "
                 "initialization", vr == VR_INT(m) ? "profile" : "coupling");
        return -1;
    }
    if (vr == VR_INT(m)) m->profile = value;
    else m->coupling = value;
    m->dirty = 1;
    return 0;
}

int model_set_input_derivative(Model *m, unsigned vr, int order, double value, char *msg)
{
    /* d f / dt -> df (coupling 0) */
    const size_t n = m->n;
    if (vr >= VR_IN(m) && vr < VR_IN(m) + n && order == 1)
        return model_set_real(m, vr + (unsigned)n, value, PHASE_RUNNING, msg);
    snprintf(msg, MODEL_MSG, "input derivative of order %d of value reference %u is not "
             "supported (only the first derivative of f)", order, vr);
    return -1;
}

/* ------------------------------------------------------------------ stepping */
int model_do_step(Model *m, double t, double h, char *msg)
{
    const size_t n = m->n;
    const StepMap *s;
    size_t i, k, cols;
    double t1, *X;
    if (m->bad_input) {
        snprintf(msg, MODEL_MSG, "step refused: an input was set to a non-finite value");
        return -1;
    }
    if (m->bad_state) {
        snprintf(msg, MODEL_MSG, "step refused: the platform state became non-finite "
                 "(diverging coupling?)");
        return -1;
    }
    if (m->coupling == 0 && m->step_stable > 0.0 && h > m->step_stable * (1.0 + 1e-9)) {
        snprintf(msg, MODEL_MSG, "step refused: h = %g s is above %g s, the largest step at "
                 "which plain coupling (Jacobi exchange, zero-order hold: coupling = 0) of "
                 "this platform with the soil FMU it was built with is stable; the motion "
                 "would grow without bound.  Use h <= %g s (the declared step, %g s, keeps "
                 "the run-up's peaks within 1 %%), or a master that projects the soil force "
                 "(coupling = 1, cosim simulate --mode cosim)", h, m->step_stable,
                 m->step_stable, m->step_declared > 0.0 ? m->step_declared : m->step_stable);
        return -1;
    }
    if (m->dirty && rebuild(m, msg) != 0) return -1;
    if (!(h / PROF(m, PROF_MAX_SUBSTEP) <= (double)MAX_SUBSTEPS + 1e-9)) {
        snprintf(msg, MODEL_MSG, "step refused: h = %g s would take %.3g substeps of "
                 "max_substep = %g s, more than %d: raise max_substep or take shorter steps",
                 h, h / PROF(m, PROF_MAX_SUBSTEP), PROF(m, PROF_MAX_SUBSTEP), MAX_SUBSTEPS);
        return -1;
    }
    s = step_map(m, h, gyro_speed(m, t, h));
    if (!s) {
        snprintf(msg, MODEL_MSG, "the step maps for h = %g s could not be computed", h);
        return -1;
    }
    k = s->k;
    cols = 2 * n + 4 * k * n + (m->coupling == 0 ? 2 * n : 3 * n);
    if (m->nX < cols) {
        free(m->X);
        m->X = (double *)malloc(cols * sizeof(double));
        if (!m->X) {
            m->nX = 0;
            snprintf(msg, MODEL_MSG, "out of memory");
            return -1;
        }
        m->nX = cols;
    }
    X = m->X;
    m->t = t;
    t1 = t + h;
    memcpy(X, m->q, n * sizeof(double));
    memcpy(X + n, m->v, n * sizeof(double));
    {
        double *Fs = X + 2 * n, *dFs = Fs + k * n, *Fe = dFs + k * n, *dFe = Fe + k * n;
        if (k == 1) {
            if (m->start_t == t) {
                memcpy(Fs, m->start_F, n * sizeof(double));
                memcpy(dFs, m->start_F + n, n * sizeof(double));
            } else {
                rotor_node(m, t, 0, Fs, dFs);
            }
            rotor_node(m, t1, 1, Fe, dFe);
            m->start_t = t1;
            if (is_breakpoint(m, t1)) {
                rotor_node(m, t1, 0, m->start_F, m->start_F + n);
            } else {
                memcpy(m->start_F, Fe, n * sizeof(double));
                memcpy(m->start_F + n, dFe, n * sizeof(double));
            }
        } else {
            for (i = 0; i < k; i++) {
                rotor_node(m, t + (double)i * s->hs, 0, Fs + i * n, dFs + i * n);
                rotor_node(m, t + (double)(i + 1) * s->hs, 1, Fe + i * n, dFe + i * n);
            }
        }
        m->end_t = t1;
        memcpy(m->end_F, Fe + (k - 1) * n, n * sizeof(double));
        memcpy(m->end_F + n, dFe + (k - 1) * n, n * sizeof(double));
    }
    if (m->coupling == 0) {
        memcpy(X + 2 * n + 4 * k * n, m->inp, 2 * n * sizeof(double));
        la_matvec(5 * n, cols, s->M0, X, m->y);
    } else {
        memcpy(X + 2 * n + 4 * k * n, m->inp + 2 * n, 3 * n * sizeof(double));
        la_matvec(5 * n, cols, s->M1, X, m->y);
    }
    for (i = 0; i < 5 * n; i++) {
        if (!isfinite(m->y[i])) {  /* the core restores what this step touched */
            snprintf(msg, MODEL_MSG, "step refused: the platform state would become "
                     "non-finite (diverging coupling?)");
            return -1;
        }
    }
    {
        double scale[2 * NFULL_MAX];
        model_get_nominals(m, scale);
        for (i = 0; i < n; i++) {
            if (fabs(m->y[i]) > RUNAWAY * scale[i]) {
                snprintf(msg, MODEL_MSG, "step refused: the motion of DOF %lu would reach %g, "
                         "%g times its scale %g (the platform's unbalance response): the "
                         "coupled run diverges - in plain coupling (coupling = 0) a step above "
                         "the stable step does so%s", (unsigned long)i, m->y[i],
                         fabs(m->y[i]) / scale[i], scale[i],
                         m->step_stable > 0.0 ? "" : " (this FMU was built without the soil, "
                         "so it does not know that step)");
                return -1;
            }
        }
    }
    memcpy(m->q, m->y, n * sizeof(double));
    memcpy(m->v, m->y + n, n * sizeof(double));
    memcpy(m->d, m->y + 2 * n, 3 * n * sizeof(double));
    m->t = t1;
    if (m->coupling == 0 && m->step_declared > 0.0 && h > m->step_declared * (1.0 + 1e-9) &&
        !m->warned_declared) {
        m->warned_declared = 1;
        snprintf(msg, MODEL_MSG, "h = %g s is above the declared step %g s (DefaultExperiment: "
                 "plain coupling keeps the run-up's peaks within 1 %% up to it); the results "
                 "lose accuracy (said once)", h, m->step_declared);
        return 1;
    }
    return 0;
}

/* ------------------------------------------------------------------ model exchange */
size_t model_num_states(const Model *m) { return 2 * m->n; }

void model_get_states(const Model *m, double *x)
{
    memcpy(x, m->q, m->n * sizeof(double));
    memcpy(x + m->n, m->v, m->n * sizeof(double));
}

int model_set_states(Model *m, const double *x, char *msg)
{
    size_t i;
    for (i = 0; i < 2 * m->n; i++) {
        if (!isfinite(x[i])) {
            snprintf(msg, MODEL_MSG, "continuous state %lu is not finite", (unsigned long)i);
            return -1;
        }
    }
    memcpy(m->q, x, m->n * sizeof(double));
    memcpy(m->v, x + m->n, m->n * sizeof(double));
    return 0;
}

/* The motion scale (ssi_kernel/nominals.py, the same formula): the platform's response to
 * its unbalance where inertia dominates, q_i = m_r e_r sum_j |J^-1_ij| g_j with g_j the
 * modulus of the harmonic force's direction, |g_h + i g_v| (planar: 1 on w, u and h_r on
 * phi); velocities q_i omega_top (the profile's highest speed). */
void model_get_nominals(const Model *m, double *nominal)
{
    const size_t n = m->n;
    const double me = m->me;
    double omega = 0.0;
    size_t i, j;
    for (i = 0; i < m->nprof; i++)
        if (m->prof_w[i] > omega) omega = m->prof_w[i];
    if (!(omega > 0.0)) omega = 1.0;
    for (i = 0; i < n; i++) {
        double q = 0.0;
        for (j = 0; j < n; j++)
            q += fabs(m->Jinv[i * n + j]) * me * sqrt(m->gh[j] * m->gh[j] + m->gv[j] * m->gv[j]);
        if (!(q > 0.0 && isfinite(q))) q = 1e-3;
        nominal[i] = q;
        nominal[n + i] = q * omega;
    }
}

/* ------------------------------------------------------------------ FMU state */
size_t model_state_size(const Model *m)
{
    const size_t n = m->n;
    return NPAR_MAX + 11 * n * n + 2 + 10 * n + 5 * n + 6 + 4 * n;
}

void model_state_save(const Model *m, double *b)
{
    const size_t n = m->n;
    memcpy(b, m->par, NPAR_MAX * sizeof(double)); b += NPAR_MAX;
    memcpy(b, m->K_if, n * n * sizeof(double)); b += n * n;
    memcpy(b, m->C_if, n * n * sizeof(double)); b += n * n;
    memcpy(b, m->SJ, 9 * n * n * sizeof(double)); b += 9 * n * n;
    *b++ = m->profile;
    *b++ = m->coupling;
    memcpy(b, m->q, n * sizeof(double)); b += n;
    memcpy(b, m->v, n * sizeof(double)); b += n;
    memcpy(b, m->d, 3 * n * sizeof(double)); b += 3 * n;
    memcpy(b, m->inp, 5 * n * sizeof(double)); b += 5 * n;
    memcpy(b, m->end_F, 2 * n * sizeof(double)); b += 2 * n;
    memcpy(b, m->start_F, 2 * n * sizeof(double)); b += 2 * n;
    *b++ = m->t;
    *b++ = m->end_t;
    *b++ = m->start_t;
    *b++ = m->bad_input;
    *b++ = m->bad_state;
    *b++ = m->dirty;
}

int model_state_restore(Model *m, const double *b, char *msg)
{
    const size_t n = m->n;
    int changed = memcmp(b, m->par, NPAR_MAX * sizeof(double)) != 0 ||
                  memcmp(b + NPAR_MAX, m->K_if, n * n * sizeof(double)) != 0 ||
                  memcmp(b + NPAR_MAX + n * n, m->C_if, n * n * sizeof(double)) != 0 ||
                  memcmp(b + NPAR_MAX + 2 * n * n, m->SJ, 9 * n * n * sizeof(double)) != 0 ||
                  b[NPAR_MAX + 11 * n * n] != m->profile ||
                  b[NPAR_MAX + 11 * n * n + 1] != m->coupling;
    (void)msg;
    memcpy(m->par, b, NPAR_MAX * sizeof(double)); b += NPAR_MAX;
    memcpy(m->K_if, b, n * n * sizeof(double)); b += n * n;
    memcpy(m->C_if, b, n * n * sizeof(double)); b += n * n;
    memcpy(m->SJ, b, 9 * n * n * sizeof(double)); b += 9 * n * n;
    m->profile = (int)*b++;
    m->coupling = (int)*b++;
    memcpy(m->q, b, n * sizeof(double)); b += n;
    memcpy(m->v, b, n * sizeof(double)); b += n;
    memcpy(m->d, b, 3 * n * sizeof(double)); b += 3 * n;
    memcpy(m->inp, b, 5 * n * sizeof(double)); b += 5 * n;
    memcpy(m->end_F, b, 2 * n * sizeof(double)); b += 2 * n;
    memcpy(m->start_F, b, 2 * n * sizeof(double)); b += 2 * n;
    m->t = *b++;
    m->end_t = *b++;
    m->start_t = *b++;
    m->bad_input = (unsigned)*b++;
    m->bad_state = *b++ != 0.0;
    if (changed || *b != 0.0) m->dirty = 1;
    if (m->dirty) {
        /* rebuilt lazily (keeps the restored force caches: rebuild would clear them) */
        const double et = m->end_t, st = m->start_t;
        char tmp[MODEL_MSG];
        if (rebuild(m, tmp) == 0) {
            m->end_t = et;
            m->start_t = st;
        }
    }
    return 0;
}

/* ------------------------------------------------------------------ events, Jacobians */
int model_next_event(const Model *m, double t, double *t_event)
{
    size_t i;
    for (i = 1; i < m->nprof; i++) {
        if (m->prof_t[i] > t + TIME_TOL) {
            *t_event = m->prof_t[i];
            return 1;
        }
    }
    return 0;
}

/* d der(v) / d(f, q, v) = -J^-1 (I, K_if, C_if + omega(t) G1); der(q) = v; the outputs q, v
 * are states,
 * the rotor force, the projected velocity, omega_r and psi do not depend on the knowns. */
int model_directional_derivative(Model *m, const unsigned *unknown, size_t nu,
                                 const unsigned *known, size_t nk, const double *dknown,
                                 double *dunknown, char *msg)
{
    const size_t n = m->n;
    double df[NFULL_MAX] = {0}, dq[NFULL_MAX] = {0}, dv[NFULL_MAX] = {0}, r[NFULL_MAX];
    double w = 0.0, b, psi;
    size_t i, j, k;
    if (m->dirty && rebuild(m, msg) != 0) return -1;
    if (m->Jp != 0.0) speed_state(m, m->time, 0, &w, &b, &psi);
    for (k = 0; k < nk; k++) {
        const unsigned vr = known[k];
        if (vr >= VR_IN(m) && vr < VR_IN(m) + n) df[vr - VR_IN(m)] += dknown[k];
        else if (vr >= VR_IN(m) + n && vr < VR_OUT(m)) continue; /* df, pf: no effect here */
        else if (vr >= VR_OUT(m) && vr < VR_OUT(m) + n) dq[vr - VR_OUT(m)] += dknown[k];
        else if (vr >= VR_OUT(m) + n && vr < VR_OUT(m) + 2 * n) dv[vr - VR_OUT(m) - n] += dknown[k];
        else {
            snprintf(msg, MODEL_MSG, "value reference %u is neither an input nor a state", vr);
            return -1;
        }
    }
    for (i = 0; i < n; i++) {
        double s = -df[i];
        for (j = 0; j < n; j++) s -= m->K_if[i * n + j] * dq[j] + m->C_if[i * n + j] * dv[j];
        r[i] = s;
    }
    for (k = 0; k < nu; k++) {
        const unsigned vr = unknown[k];
        if (vr >= VR_OUT(m) && vr < VR_OUT(m) + n) dunknown[k] = dq[vr - VR_OUT(m)];
        else if (vr >= VR_OUT(m) + n && vr < VR_OUT(m) + 2 * n) dunknown[k] = dv[vr - VR_OUT(m) - n];
        else if (vr >= VR_OUT(m) + 2 * n && vr < VR_DER(m)) dunknown[k] = 0.0;
        else if (vr >= VR_DER(m) && vr < VR_DER(m) + n) dunknown[k] = dv[vr - VR_DER(m)];
        else if (vr >= VR_DER(m) + n && vr < VR_INT(m)) {
            const size_t row = vr - VR_DER(m) - n;
            double s = 0.0;
            for (j = 0; j < n; j++)
                s += m->Jinv[row * n + j] * r[j] - w * m->JG[row * n + j] * dv[j];
            dunknown[k] = s;
        } else {
            snprintf(msg, MODEL_MSG, "value reference %u is neither an output nor a derivative",
                     vr);
            return -1;
        }
    }
    return 0;
}
