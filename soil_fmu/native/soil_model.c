/* The soil impedance model of the native soil FMU (model side of ssi_kernel/c/model.h).
 *
 * The soil model of the JSON contract (docs/contracts.md),
 *
 *     x' = A x + B q,     f = D0 q + D1 q' + C x,     K(s) = D0 + s D1 + C (sI - A)^-1 B,
 *
 * read from resources/model.dat (written by cosim.nativebuild), with the variables,
 * outputs and exact stepping of ssi_kernel/soil_stepper.py (the Python soil FMU):
 *
 * Co-simulation: over a step h the input motion is the cubic
 *     q(tau) = q + v tau + a tau^2/2 + j tau^3/6
 * of the inputs (q, v_q, a_q, j_q; a, j also from fmi2SetRealInputDerivatives), and the
 * state, the force moments mu_k = int_0^h (h - tau)^k / k! f dtau (k = 0, 1, 2) and the
 * same moments of the memory force C x are one exact linear map of [x; q; v; a; j],
 * read off one matrix exponential of the system with the input chain and the force
 * integrators appended (cached per step size).  The work int f . q' dtau follows from the
 * moments by parts.  After the step the effective motion is the cubic's end value.
 *
 * Model exchange: states [x; work; work_memory] with
 *     x' = A x + B q,   work' = f . v,   work_memory' = (C x) . v,
 * q and v being the inputs (a, j unused).
 *
 * Outputs for the effective motion (q, v): f, m = C x, dm = C (A x + B q), the projected
 * force pf0..pf2 (Taylor coefficients of the L2 projection onto quadratics over the next
 * interface_step of the force for the motion held at q) and SJ, with which the projection
 * for the velocity cubic d = (v, a, j) is pf + SJ d; work and work_memory.
 *
 * Value references (n DOFs, nx states): the blocks of soil_config.h, generated from the
 * table that writes the modelDescription (ssi_kernel/fmu_layout.py, SOIL_LAYOUT):
 *   inputs q, v_q, a_q, j_q; outputs f, m, dm, pf0, pf1, pf2 (n each), work,
 *   work_memory [J] (model-exchange states); parameter interface_step [s] (tunable);
 *   D0, D1 (n^2 each, calculated, fixed); SJ (9 n^2, calculated, tunable: follows
 *   interface_step); x[k] (nx), der(x[k]) (nx), der(work), der(work_memory).
 * The code relies on the inputs coming first (4n of them, block by block) and the six
 * output blocks and the two work outputs following in that order.
 */
#include "model.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "linalg.h"
#include "resource.h"
#include "soil_config.h"
#include "stepmap.h"

#define DEFAULT_STEP 1e-3
/* a state this many times its nominal (the builder's motion scale) is a diverging run */
#define RUNAWAY 1e6

typedef struct {
    double *M; /* (nx + 6n) x (nx + 4n): [x(h); mu(f); mu(Cx)] from [x; q; v; a; j] */
    double *E; /* 4n x 4n: [q(h); q'(h); -q''(h); j] from [q; v; a; j] */
} StepMap;

struct Model {
    char guid[128];
    char info[MODEL_MSG]; /* logged on instantiation: the band the model was fitted on */
    size_t n, nx;
    double *A, *B, *C, *D0, *D1, *CA, *CB;
    /* interface */
    double h_if;
    double *SJ; /* 3n x 3n */
    double *O;  /* 6n x (nx + 2n): [f; m; dm; pf] from [x; q; v] */
    StepMap maps[MAP_CACHE];
    MapRing ring; /* the step sizes of maps[] */
    /* evolving */
    double *x, work, work_memory;
    double *inp; /* 4n: q, v, a, j as set */
    double *eff; /* 2n: effective q, v */
    unsigned bad_input; /* bit k: input k was set to a non-finite value, not since cleared */
    int bad_state;
    /* scratch */
    double *out; int out_valid;
    double *z, *y, *end, *nominal;
    int has_nominal; /* the nominals came from the builder (the platform's motion) */
    /* value-reference layout: off[k] the first of block k (soil_config.h) */
    unsigned off[SOIL_NBLOCKS + 1];
};

/* ------------------------------------------------------------------ reading the model */
/* next whitespace-separated token of *p, NUL-terminated in place */
static int expect(char **p, const char *word, char *msg)
{
    const char *t = res_token(p);
    if (!t || strcmp(t, word) != 0) {
        snprintf(msg, MODEL_MSG, "model.dat: expected '%s', found '%s'", word, t ? t : "end of file");
        return -1;
    }
    return 0;
}

static int read_count(char **p, const char *word, size_t *value, char *msg)
{
    char *t, *end;
    long v;
    if (expect(p, word, msg)) return -1;
    t = res_token(p);
    v = t ? strtol(t, &end, 10) : -1;
    if (!t || *end || v < 0 || v > 100000) {
        snprintf(msg, MODEL_MSG, "model.dat: bad count for '%s'", word);
        return -1;
    }
    *value = (size_t)v;
    return 0;
}

static double *read_numbers(char **p, const char *word, size_t count, char *msg)
{
    double *a;
    size_t i;
    a = (double *)calloc(count ? count : 1, sizeof(double));
    if (!a) {
        snprintf(msg, MODEL_MSG, "out of memory reading %s", word);
        return NULL;
    }
    for (i = 0; i < count; i++) {
        char *t = res_token(p);
        double v = 0.0;
        if (!t || res_number(t, &v) != 0) {
            snprintf(msg, MODEL_MSG, "model.dat: %s needs %lu finite numbers, entry %lu is '%s'",
                     word, (unsigned long)count, (unsigned long)i + 1, t ? t : "missing");
            free(a);
            return NULL;
        }
        a[i] = v;
    }
    return a;
}

static double *read_matrix(char **p, const char *word, size_t count, char *msg)
{
    return expect(p, word, msg) ? NULL : read_numbers(p, word, count, msg);
}

/* ------------------------------------------------------------------ exact maps */
/* The system with the force integrators appended, z = [x; mu0; mu1; mu2],
 *     x' = A x + B q,  mu0' = C x (+ D0 q + D1 dq/dt),  mu1' = mu0,  mu2' = mu1,
 * driven by the motion cubic and its derivatives (vl_chain_map): S (nx x (nx + 4n)) the
 * end state and F (3n x (nx + 4n)) the force moments, both from [x; q; v; a; j], for the
 * feedthrough D0, D1 (with_feedthrough) or none (the memory force C x). */
static int moment_maps(const Model *m, int with_feedthrough, double h, double *S, double *F)
{
    const size_t n = m->n, nx = m->nx, nz = nx + 3 * n, nc = nx + 4 * n, ni = 4 * n;
    double *Fz = (double *)calloc(nz * nz, sizeof(double));
    double *Gz = (double *)calloc(nz * ni, sizeof(double));
    double *Phi = (double *)malloc(nz * nz * sizeof(double));
    double *Gam = (double *)malloc(nz * ni * sizeof(double));
    size_t i, j, k;
    int rc = -1;
    if (Fz && Gz && Phi && Gam) {
        for (i = 0; i < nx; i++) {
            for (j = 0; j < nx; j++) Fz[i * nz + j] = m->A[i * nx + j];
            for (j = 0; j < n; j++) Gz[i * ni + j] = m->B[i * n + j];
        }
        for (i = 0; i < n; i++) {
            for (j = 0; j < nx; j++) Fz[(nx + i) * nz + j] = m->C[i * nx + j];
            if (with_feedthrough) {
                for (j = 0; j < n; j++) {
                    Gz[(nx + i) * ni + j] = m->D0[i * n + j];
                    Gz[(nx + i) * ni + n + j] = m->D1[i * n + j];
                }
            }
            for (k = 1; k < 3; k++) Fz[(nx + k * n + i) * nz + nx + (k - 1) * n + i] = 1.0;
        }
        rc = vl_chain_map(nz, n, 4, Fz, Gz, h, Phi, Gam);
    }
    if (rc == 0) {
        for (i = 0; i < nz; i++) {
            double *dst = i < nx ? (S ? S + i * nc : NULL) : F + (i - nx) * nc;
            if (!dst) continue;
            for (j = 0; j < nx; j++) dst[j] = Phi[i * nz + j];
            for (j = 0; j < ni; j++) dst[nx + j] = Gam[i * ni + j];
        }
    }
    free(Fz); free(Gz); free(Phi); free(Gam);
    return rc;
}

static void free_map(StepMap *s)
{
    free(s->M); free(s->E);
    s->M = s->E = NULL;
}

static const StepMap *step_map(Model *m, double h)
{
    const size_t n = m->n, nx = m->nx, nc = nx + 4 * n, q = 4 * n;
    StepMap *s;
    size_t i, k, slot;
    int found;
    slot = map_ring_slot(&m->ring, h, 0.0, &found);
    s = &m->maps[slot];
    if (found) return s;
    free_map(s);
    s->M = (double *)calloc((nx + 6 * n) * nc, sizeof(double));
    s->E = (double *)calloc(q * q, sizeof(double));
    if (!s->M || !s->E ||
        moment_maps(m, 1, h, s->M, s->M + nx * nc) != 0 ||
        moment_maps(m, 0, h, NULL, s->M + (nx + 3 * n) * nc) != 0) {
        free_map(s);
        return NULL;
    }
    /* E = [[I, hI, h^2/2 I, h^3/6 I], [0, I, hI, h^2/2 I], [0, 0, -I, -hI], [0, 0, 0, I]] */
    for (i = 0; i < n; i++) {
        const double c[4][4] = {{1.0, h, h * h / 2, h * h * h / 6},
                                {0.0, 1.0, h, h * h / 2},
                                {0.0, 0.0, -1.0, -h},
                                {0.0, 0.0, 0.0, 1.0}};
        for (k = 0; k < 16; k++) s->E[((k / 4) * n + i) * q + (k % 4) * n + i] = c[k / 4][k % 4];
    }
    map_ring_set(&m->ring, slot, h, 0.0);
    return s;
}

/* SJ and the output matrix for the interface step h */
static int set_interface_step(Model *m, double h, char *msg)
{
    const size_t n = m->n, nx = m->nx, nc = nx + 4 * n, no = nx + 2 * n;
    double H[9], Hinv[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, *F, *P;
    const double fact[6] = {1.0, 1.0, 2.0, 6.0, 24.0, 120.0};
    size_t piv[3], i, j, k, l;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            double p = 1.0;
            for (k = 0; k < i + j + 1; k++) p *= h;
            H[i * 3 + j] = p / fact[i + j + 1];
        }
    }
    F = (double *)malloc(3 * n * nc * sizeof(double));
    P = (double *)calloc(3 * n * nc, sizeof(double));
    if (!F || !P || moment_maps(m, 1, h, NULL, F) != 0 || la_solve(3, 3, H, Hinv, piv) != 0) {
        free(F); free(P);
        snprintf(msg, MODEL_MSG, "interface_step = %g s: the interface maps could not be "
                 "computed", h);
        return -1;
    }
    /* P = kron(Hinv, I_n) F: rows (k, i) */
    for (k = 0; k < 3; k++)
        for (i = 0; i < n; i++)
            for (l = 0; l < 3; l++) {
                const double c = Hinv[k * 3 + l];
                for (j = 0; j < nc; j++) P[(k * n + i) * nc + j] += c * F[(l * n + i) * nc + j];
            }
    for (i = 0; i < 3 * n; i++)
        for (j = 0; j < 3 * n; j++) m->SJ[i * 3 * n + j] = P[i * nc + nx + n + j];
    memset(m->O, 0, 6 * n * no * sizeof(double));
    for (i = 0; i < n; i++) {
        double *f = m->O + i * no, *mm = m->O + (n + i) * no, *dm = m->O + (2 * n + i) * no;
        for (j = 0; j < nx; j++) {
            f[j] = m->C[i * nx + j];
            mm[j] = m->C[i * nx + j];
            dm[j] = m->CA[i * nx + j];
        }
        for (j = 0; j < n; j++) {
            f[nx + j] = m->D0[i * n + j];
            f[nx + n + j] = m->D1[i * n + j];
            dm[nx + j] = m->CB[i * n + j];
        }
    }
    for (i = 0; i < 3 * n; i++)
        for (j = 0; j < nx + n; j++) m->O[(3 * n + i) * no + j] = P[i * nc + j];
    m->h_if = h;
    m->out_valid = 0;
    free(F); free(P);
    return 0;
}

/* ------------------------------------------------------------------ life cycle */
void model_free(Model *m)
{
    size_t i;
    if (!m) return;
    for (i = 0; i < MAP_CACHE; i++) free_map(&m->maps[i]);
    free(m->A); free(m->B); free(m->C); free(m->D0); free(m->D1); free(m->CA); free(m->CB);
    free(m->SJ); free(m->O); free(m->x); free(m->inp); free(m->eff); free(m->out);
    free(m->z); free(m->y); free(m->end); free(m->nominal);
    free(m);
}

void model_reset(Model *m)
{
    memset(m->x, 0, (m->nx ? m->nx : 1) * sizeof(double));
    memset(m->inp, 0, 4 * m->n * sizeof(double));
    memset(m->eff, 0, 2 * m->n * sizeof(double));
    m->work = m->work_memory = 0.0;
    m->bad_input = 0u;
    m->bad_state = 0;
    m->out_valid = 0;
}

Model *model_load(const char *dir, char *msg)
{
    char path[4096], *text, *p, *t;
    Model *m;
    size_t n, nx, i;
    if (snprintf(path, sizeof path, "%s/model.dat", dir) >= (int)sizeof path) {
        snprintf(msg, MODEL_MSG, "the resource path is too long");
        return NULL;
    }
    text = res_read_file(path, msg);
    if (!text) return NULL;
    p = text;
    m = (Model *)calloc(1, sizeof(Model));
    if (!m) {
        free(text);
        snprintf(msg, MODEL_MSG, "out of memory");
        return NULL;
    }
    if (expect(&p, "ssi-soil-model", msg) || expect(&p, "1", msg) || expect(&p, "guid", msg))
        goto fail;
    t = res_token(&p);
    if (!t || strlen(t) >= sizeof m->guid) {
        snprintf(msg, MODEL_MSG, "model.dat: the guid is missing or longer than %lu "
                 "characters", (unsigned long)sizeof m->guid - 1);
        goto fail;
    }
    strcpy(m->guid, t);
    if (read_count(&p, "n", &n, msg) || read_count(&p, "nx", &nx, msg)) goto fail;
    if (n < 1 || n > 6) {
        snprintf(msg, MODEL_MSG, "model.dat: n = %lu DOFs, must be 1 to 6", (unsigned long)n);
        goto fail;
    }
    m->n = n;
    m->nx = nx;
    if (!(m->A = read_matrix(&p, "A", nx * nx, msg)) || !(m->B = read_matrix(&p, "B", nx * n, msg)) ||
        !(m->C = read_matrix(&p, "C", n * nx, msg)) || !(m->D0 = read_matrix(&p, "D0", n * n, msg)) ||
        !(m->D1 = read_matrix(&p, "D1", n * n, msg)))
        goto fail;
    t = res_token(&p); /* optional: the states' nominals (the builder's motion scale) */
    if (t && strcmp(t, "nominal") == 0) {
        if (!(m->nominal = read_numbers(&p, "nominal", nx + 2, msg))) goto fail;
        m->has_nominal = 1;
        for (i = 0; i < nx + 2; i++) {
            if (!(m->nominal[i] > 0.0)) {
                snprintf(msg, MODEL_MSG, "model.dat: nominal %lu is %g, must be positive",
                         (unsigned long)i + 1, m->nominal[i]);
                goto fail;
            }
        }
        t = res_token(&p);
    }
    if (t && strcmp(t, "band") == 0) { /* optional: the fitted band [rad/s] */
        double *band = read_numbers(&p, "band", 2, msg);
        if (!band) goto fail;
        if (!(band[0] >= 0.0 && band[1] > band[0])) {
            snprintf(msg, MODEL_MSG, "model.dat: band %g-%g rad/s is not an interval",
                     band[0], band[1]);
            free(band);
            goto fail;
        }
        snprintf(m->info, sizeof m->info, "the soil model was fitted on %.4g-%.4g rad/s (the "
                 "table's rows); above %.4g rad/s it extrapolates (K -> D0 + i Omega D1) "
                 "and no data checks it", band[0], band[1], band[1]);
        free(band);
        t = res_token(&p);
    }
    if (!t || strcmp(t, "end") != 0) {
        snprintf(msg, MODEL_MSG, "model.dat: expected 'end', found '%s'", t ? t : "the end of "
                 "the file");
        goto fail;
    }
    free(text);
    text = NULL;
    m->CA = (double *)calloc(n * (nx ? nx : 1), sizeof(double));
    m->CB = (double *)calloc(n * n, sizeof(double));
    m->SJ = (double *)calloc(9 * n * n, sizeof(double));
    m->O = (double *)calloc(6 * n * (nx + 2 * n), sizeof(double));
    m->x = (double *)calloc(nx ? nx : 1, sizeof(double));
    m->inp = (double *)calloc(4 * n, sizeof(double));
    m->eff = (double *)calloc(2 * n, sizeof(double));
    m->out = (double *)calloc(6 * n + 2, sizeof(double));
    m->z = (double *)calloc(nx + 4 * n, sizeof(double));
    m->y = (double *)calloc(nx + 6 * n, sizeof(double));
    m->end = (double *)calloc(4 * n, sizeof(double));
    if (!m->nominal) {
        m->nominal = (double *)malloc((nx + 2) * sizeof(double));
        if (m->nominal)
            for (i = 0; i < nx + 2; i++) m->nominal[i] = 1.0;
    }
    if (!m->CA || !m->CB || !m->SJ || !m->O || !m->x || !m->inp || !m->eff || !m->out ||
        !m->z || !m->y || !m->end || !m->nominal) {
        snprintf(msg, MODEL_MSG, "out of memory");
        goto fail;
    }
    if (nx) la_matmul(n, nx, nx, m->C, m->A, m->CA);
    la_matmul(n, nx, n, m->C, m->B, m->CB);
    map_ring_clear(&m->ring);
    if (set_interface_step(m, DEFAULT_STEP, msg)) goto fail;
    soil_offsets(n, nx, m->off);
    return m;
fail:
    free(text);
    model_free(m);
    return NULL;
}

const char *model_guid(const Model *m) { return m->guid; }

const char *model_info(const Model *m) { return m->info[0] ? m->info : NULL; }
unsigned model_num_variables(const Model *m) { return m->off[SOIL_NBLOCKS]; }

/* ------------------------------------------------------------------ values */
static const double *outputs(Model *m)
{
    const size_t n = m->n, nx = m->nx;
    if (!m->out_valid) {
        memcpy(m->z, m->x, nx * sizeof(double));
        memcpy(m->z + nx, m->eff, 2 * n * sizeof(double));
        la_matvec(6 * n, nx + 2 * n, m->O, m->z, m->out);
        m->out[6 * n] = m->work;
        m->out[6 * n + 1] = m->work_memory;
        m->out_valid = 1;
    }
    return m->out;
}

void model_get_derivatives(Model *m, double *dx)
{
    const size_t n = m->n, nx = m->nx;
    const double *out = outputs(m), *q = m->eff, *v = m->eff + n;
    size_t i, j;
    double pw = 0.0, pm = 0.0;
    for (i = 0; i < nx; i++) {
        double s = 0.0;
        for (j = 0; j < nx; j++) s += m->A[i * nx + j] * m->x[j];
        for (j = 0; j < n; j++) s += m->B[i * n + j] * q[j];
        dx[i] = s;
    }
    for (i = 0; i < n; i++) {
        pw += out[i] * v[i];
        pm += out[n + i] * v[i];
    }
    dx[nx] = pw;
    dx[nx + 1] = pm;
}

int model_get_real(Model *m, unsigned vr, double *value, char *msg)
{
    const size_t nx = m->nx;
    (void)msg;
    if (vr < m->off[SOIL_F]) *value = m->inp[vr];
    else if (vr < m->off[SOIL_INTERFACE_STEP]) *value = outputs(m)[vr - m->off[SOIL_F]];
    else if (vr == m->off[SOIL_INTERFACE_STEP]) *value = m->h_if;
    else if (vr < m->off[SOIL_D1]) *value = m->D0[vr - m->off[SOIL_D0]];
    else if (vr < m->off[SOIL_SJ]) *value = m->D1[vr - m->off[SOIL_D1]];
    else if (vr < m->off[SOIL_X]) *value = m->SJ[vr - m->off[SOIL_SJ]];
    else if (vr < m->off[SOIL_DER_X]) *value = m->x[vr - m->off[SOIL_X]];
    else {
        double *dx = (double *)malloc((nx + 2) * sizeof(double));
        if (!dx) {
            snprintf(msg, MODEL_MSG, "out of memory");
            return -1;
        }
        model_get_derivatives(m, dx);
        *value = vr < m->off[SOIL_DER_WORK] ? dx[vr - m->off[SOIL_DER_X]]
                                              : dx[nx + (vr - m->off[SOIL_DER_WORK])];
        free(dx);
    }
    return 0;
}

static const char *kind_of(const Model *m, unsigned vr)
{
    if (vr < m->off[SOIL_WORK]) return "an output";
    if (vr < m->off[SOIL_INTERFACE_STEP]) return "an output (a model-exchange state)";
    if (vr < m->off[SOIL_X]) return "a calculated parameter";
    if (vr < m->off[SOIL_DER_X]) return "a state (set it with fmi2SetContinuousStates)";
    return "a derivative";
}

int model_set_real(Model *m, unsigned vr, double value, ModelPhase phase, char *msg)
{
    const size_t n = m->n;
    (void)phase; /* the soil has no fixed parameter to set */
    if (vr < m->off[SOIL_F]) {
        if (!isfinite(value)) {
            m->bad_input |= 1u << vr;
            snprintf(msg, MODEL_MSG, "non-finite value %g for input %u ignored; the next step is "
                     "refused until it is set to a finite value", value, vr);
            return -1;
        }
        m->inp[vr] = value;
        m->bad_input &= ~(1u << vr);
        memcpy(m->eff, m->inp, 2 * n * sizeof(double));
        m->out_valid = 0;
        return 0;
    }
    if (vr == m->off[SOIL_INTERFACE_STEP]) {
        if (!(isfinite(value) && value > 0.0)) {
            snprintf(msg, MODEL_MSG, "interface_step = %g s must be positive (kept %g s)",
                     value, m->h_if);
            return -1;
        }
        if (value == m->h_if) return 0;
        return set_interface_step(m, value, msg);
    }
    snprintf(msg, MODEL_MSG, "value reference %u is %s and cannot be set", vr, kind_of(m, vr));
    return -1;
}

int model_set_input_derivative(Model *m, unsigned vr, int order, double value, char *msg)
{
    /* d^k q / dt^k -> Taylor coefficient k of the motion; of v_q: k + 1; of a_q: k + 2 */
    const size_t n = m->n;
    unsigned base, k;
    if (vr >= m->off[SOIL_F] || order < 1) {
        snprintf(msg, MODEL_MSG, "value reference %u (order %d) is not an input with "
                 "derivatives", vr, order);
        return -1;
    }
    base = vr / (unsigned)n;
    k = base + (unsigned)order;
    if (k > 3) {
        snprintf(msg, MODEL_MSG, "input derivative of order %d of input %u beyond the cubic "
                 "motion (jerk) is not supported", order, vr);
        return -1;
    }
    return model_set_real(m, (unsigned)(k * n + vr % n), value, PHASE_RUNNING, msg);
}

int model_get_integer(Model *m, unsigned vr, int *value, char *msg)
{
    (void)m; (void)value;
    snprintf(msg, MODEL_MSG, "value reference %u is not an Integer variable", vr);
    return -1;
}

int model_set_integer(Model *m, unsigned vr, int value, ModelPhase phase, char *msg)
{
    (void)m; (void)value; (void)phase;
    snprintf(msg, MODEL_MSG, "value reference %u is not an Integer variable", vr);
    return -1;
}

void model_set_time(Model *m, double t) { (void)m; (void)t; }

int model_exit_initialization(Model *m, char *msg) { (void)m; (void)msg; return 0; }

/* ------------------------------------------------------------------ stepping */
static double largest_input(const Model *m)
{
    double big = 0.0;
    size_t i;
    for (i = 0; i < 4 * m->n; i++)
        if (fabs(m->inp[i]) > big) big = fabs(m->inp[i]);
    return big;
}

int model_do_step(Model *m, double t, double h, char *msg)
{
    const size_t n = m->n, nx = m->nx;
    const StepMap *s;
    double dw = 0.0, dwm = 0.0;
    size_t i;
    (void)t;
    if (m->bad_input) {
        snprintf(msg, MODEL_MSG, "step refused: an input was set to a non-finite value");
        return -1;
    }
    if (m->bad_state) {
        snprintf(msg, MODEL_MSG, "step refused: the soil state became non-finite");
        return -1;
    }
    s = step_map(m, h);
    if (!s) {
        snprintf(msg, MODEL_MSG, "the step maps for h = %g s could not be computed", h);
        return -1;
    }
    memcpy(m->z, m->x, nx * sizeof(double));
    memcpy(m->z + nx, m->inp, 4 * n * sizeof(double));
    la_matvec(nx + 6 * n, nx + 4 * n, s->M, m->z, m->y);
    la_matvec(4 * n, 4 * n, s->E, m->inp, m->end);
    for (i = 0; i < 3 * n; i++) {
        dw += m->y[nx + i] * m->end[n + i];
        dwm += m->y[nx + 3 * n + i] * m->end[n + i];
    }
    for (i = 0; i < nx; i++) {
        if (!isfinite(m->y[i])) {
            snprintf(msg, MODEL_MSG, "step refused: the soil state would become non-finite "
                     "(largest input %g)", largest_input(m));
            return -1; /* nothing changed */
        }
        if (m->has_nominal && fabs(m->y[i]) > RUNAWAY * m->nominal[i]) {
            snprintf(msg, MODEL_MSG, "step refused: the soil state x[%lu] would reach %g, %g "
                     "times its nominal %g (from the platform motion the FMU was built for): "
                     "the coupled run diverges - a step above the stable step of its coupling "
                     "(plain coupling of the FMUs built together: see the platform FMU's "
                     "log), or inputs far beyond that motion", (unsigned long)i, m->y[i],
                     fabs(m->y[i]) / m->nominal[i], m->nominal[i]);
            return -1;
        }
    }
    if (!(isfinite(dw) && isfinite(dwm))) {
        snprintf(msg, MODEL_MSG, "step refused: the work done on the soil would become "
                 "non-finite");
        return -1;
    }
    /* the outputs after the step (force, moments) must be finite as well */
    memcpy(m->z, m->y, nx * sizeof(double));
    memcpy(m->z + nx, m->end, 2 * n * sizeof(double));
    la_matvec(6 * n, nx + 2 * n, m->O, m->z, m->out);
    m->out_valid = 0; /* m->out now holds the trial outputs */
    for (i = 0; i < 6 * n; i++) {
        if (!isfinite(m->out[i])) {
            snprintf(msg, MODEL_MSG, "step refused: the soil force would become non-finite "
                     "(largest input %g)", largest_input(m));
            return -1; /* nothing changed */
        }
    }
    memcpy(m->x, m->y, nx * sizeof(double));
    m->work += dw;
    m->work_memory += dwm;
    memcpy(m->eff, m->end, 2 * n * sizeof(double));
    m->out_valid = 0;
    return 0;
}

/* ------------------------------------------------------------------ model exchange */
size_t model_num_states(const Model *m) { return m->nx + 2; }

void model_get_states(const Model *m, double *x)
{
    memcpy(x, m->x, m->nx * sizeof(double));
    x[m->nx] = m->work;
    x[m->nx + 1] = m->work_memory;
}

int model_set_states(Model *m, const double *x, char *msg)
{
    size_t i;
    for (i = 0; i < m->nx + 2; i++) {
        if (!isfinite(x[i])) {
            snprintf(msg, MODEL_MSG, "continuous state %lu is not finite", (unsigned long)i);
            return -1;
        }
    }
    memcpy(m->x, x, m->nx * sizeof(double));
    m->work = x[m->nx];
    m->work_memory = x[m->nx + 1];
    m->out_valid = 0;
    return 0;
}

void model_get_nominals(const Model *m, double *nominal)
{
    memcpy(nominal, m->nominal, (m->nx + 2) * sizeof(double));
}

/* ------------------------------------------------------------------ FMU state */
size_t model_state_size(const Model *m) { return m->nx + 2 + 6 * m->n + 3; }

void model_state_save(const Model *m, double *buf)
{
    const size_t n = m->n, nx = m->nx;
    memcpy(buf, m->x, nx * sizeof(double));
    buf[nx] = m->work;
    buf[nx + 1] = m->work_memory;
    memcpy(buf + nx + 2, m->inp, 4 * n * sizeof(double));
    memcpy(buf + nx + 2 + 4 * n, m->eff, 2 * n * sizeof(double));
    buf[nx + 2 + 6 * n] = m->h_if;
    buf[nx + 3 + 6 * n] = m->bad_input;
    buf[nx + 4 + 6 * n] = m->bad_state;
}

int model_state_restore(Model *m, const double *buf, char *msg)
{
    const size_t n = m->n, nx = m->nx;
    const double h = buf[nx + 2 + 6 * n];
    if (h != m->h_if && set_interface_step(m, h, msg) != 0) return -1;
    memcpy(m->x, buf, nx * sizeof(double));
    m->work = buf[nx];
    m->work_memory = buf[nx + 1];
    memcpy(m->inp, buf + nx + 2, 4 * n * sizeof(double));
    memcpy(m->eff, buf + nx + 2 + 4 * n, 2 * n * sizeof(double));
    m->bad_input = (unsigned)buf[nx + 3 + 6 * n];
    m->bad_state = buf[nx + 4 + 6 * n] != 0.0;
    m->out_valid = 0;
    return 0;
}

/* ------------------------------------------------------------------ events, Jacobians */
int model_next_event(const Model *m, double t, double *t_event)
{
    (void)m; (void)t; (void)t_event;
    return 0; /* no time events */
}

/* The outputs are O [x; q; v] (linear), der(x) = A x + B q, der(work) = f . v and
 * der(work_memory) = (C x) . v (bilinear: their exact derivatives at the current point);
 * the model-exchange states work, work_memory are also outputs. */
int model_directional_derivative(Model *m, const unsigned *unknown, size_t nu,
                                 const unsigned *known, size_t nk, const double *dknown,
                                 double *dunknown, char *msg)
{
    const size_t n = m->n, nx = m->nx, nz = nx + 2 * n;
    double *dz = (double *)calloc(nz + 1, sizeof(double));
    double *dout = (double *)calloc(6 * n + 1, sizeof(double));
    const double *out = outputs(m), *v = m->eff + n;
    double dwork = 0.0, dwork_m = 0.0;
    size_t i, j, k;
    int rc = 0;
    if (!dz || !dout) {
        free(dz); free(dout);
        snprintf(msg, MODEL_MSG, "out of memory");
        return -1;
    }
    for (k = 0; k < nk && rc == 0; k++) {
        const unsigned vr = known[k];
        if (vr < m->off[SOIL_A]) dz[nx + vr] += dknown[k];    /* q, v_q */
        else if (vr < m->off[SOIL_F]) continue;               /* a, j: no effect on these */
        else if (vr == m->off[SOIL_WORK]) dwork += dknown[k]; /* the ME states */
        else if (vr == m->off[SOIL_WORK_MEMORY]) dwork_m += dknown[k];
        else if (vr >= m->off[SOIL_X] && vr < m->off[SOIL_DER_X])
            dz[vr - m->off[SOIL_X]] += dknown[k];
        else {
            snprintf(msg, MODEL_MSG, "value reference %u is neither an input nor a state", vr);
            rc = -1;
        }
    }
    if (rc == 0) la_matvec(6 * n, nz, m->O, dz, dout);
    for (k = 0; k < nu && rc == 0; k++) {
        const unsigned vr = unknown[k];
        if (vr >= m->off[SOIL_F] && vr < m->off[SOIL_WORK])
            dunknown[k] = dout[vr - m->off[SOIL_F]];
        else if (vr == m->off[SOIL_WORK]) dunknown[k] = dwork;
        else if (vr == m->off[SOIL_WORK_MEMORY]) dunknown[k] = dwork_m;
        else if (vr >= m->off[SOIL_DER_X] && vr < m->off[SOIL_DER_WORK]) {
            const size_t row = vr - m->off[SOIL_DER_X];
            double s = 0.0;
            for (j = 0; j < nx; j++) s += m->A[row * nx + j] * dz[j];
            for (j = 0; j < n; j++) s += m->B[row * n + j] * dz[nx + j];
            dunknown[k] = s;
        } else if (vr == m->off[SOIL_DER_WORK] || vr == m->off[SOIL_DER_WORK_MEMORY]) {
            /* d(g . v) = dg . v + g . dv, g = f (rows 0..n) or C x (rows n..2n) */
            const size_t off = vr == m->off[SOIL_DER_WORK] ? 0 : n;
            double s = 0.0;
            for (i = 0; i < n; i++) s += dout[off + i] * v[i] + out[off + i] * dz[nx + n + i];
            dunknown[k] = s;
        } else {
            snprintf(msg, MODEL_MSG, "value reference %u is neither an output nor a derivative",
                     vr);
            rc = -1;
        }
    }
    free(dz); free(dout);
    return rc;
}
