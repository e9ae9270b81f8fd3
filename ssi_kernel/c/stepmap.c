/* The Van Loan step map of a system with a polynomial input, and the cache of step maps
 * (stepmap.h): shared by the soil and the platform models. */
#include "stepmap.h"

#include <stdlib.h>

#include "linalg.h"

int vl_chain_map(size_t nz, size_t nu, size_t nc, const double *F, const double *G,
                 double h, double *Phi, double *Gamma)
{
    const size_t ni = nc * nu, N = nz + ni;
    double *M = (double *)calloc(N * N, sizeof(double));
    double *E = (double *)malloc(N * N * sizeof(double));
    size_t i, j, k;
    int rc = -1;
    if (M && E) {
        for (i = 0; i < nz; i++) {
            for (j = 0; j < nz; j++) M[i * N + j] = h * F[i * nz + j];
            for (j = 0; j < ni; j++) M[i * N + nz + j] = h * G[i * ni + j];
        }
        for (k = 0; k + 1 < nc; k++) /* the chain c_k' = c_{k+1} */
            for (i = 0; i < nu; i++) M[(nz + k * nu + i) * N + nz + (k + 1) * nu + i] = h;
        rc = la_expm_balanced(N, M, E) == 0 ? 0 : -1;
        if (rc == 0) {
            for (i = 0; i < nz; i++) {
                for (j = 0; j < nz; j++) Phi[i * nz + j] = E[i * N + j];
                for (j = 0; j < ni; j++) Gamma[i * ni + j] = E[i * N + nz + j];
            }
        }
    }
    free(M);
    free(E);
    return rc;
}

void map_ring_clear(MapRing *r)
{
    size_t i;
    for (i = 0; i < MAP_CACHE; i++) r->h[i] = r->w[i] = -1.0;
    r->count = r->next = 0;
}

size_t map_ring_slot(MapRing *r, double h, double w, int *found)
{
    size_t i, slot;
    for (i = 0; i < r->count; i++) {
        if (r->h[i] == h && r->w[i] == w) {
            *found = 1;
            return i;
        }
    }
    *found = 0;
    slot = r->next;
    r->next = (r->next + 1) % MAP_CACHE;
    if (r->count < MAP_CACHE) r->count++;
    r->h[slot] = -1.0;
    return slot;
}

void map_ring_set(MapRing *r, size_t slot, double h, double w)
{
    r->h[slot] = h;
    r->w[slot] = w;
}
