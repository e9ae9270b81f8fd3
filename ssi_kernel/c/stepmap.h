/* What the two models' exact steps share: the Van Loan exponential of a linear system
 * driven by a polynomial input, and a small cache of step maps keyed by the step size (and a speed).
 */
#ifndef SSI_STEPMAP_H
#define SSI_STEPMAP_H

#include <stddef.h>

#include "model.h"

/* step maps a model keeps (a master that alternates a few step sizes reuses them) */
#define MAP_CACHE 8

/* The exact map over a step h of
 *     z' = F z + G c(tau),   c = (c_0, .., c_{nc-1}),   c_k' = c_{k+1},  c_{nc-1}' = 0,
 * i.e. an input polynomial of degree nc - 1 carried as a chain of nc blocks of nu:
 *     exp(h [[F, G], [0, N]]) = [[Phi, Gamma], [0, e^{hN}]]
 * (Van Loan 1978).  F: nz x nz, G: nz x (nc nu), both row-major; writes Phi (nz x nz) and
 * Gamma (nz x nc nu).  Returns 0, or -1 (out of memory, or the exponential failed). */
SSI_HIDDEN int vl_chain_map(size_t nz, size_t nu, size_t nc, const double *F,
                              const double *G, double h, double *Phi, double *Gamma);

/* A ring of MAP_CACHE slots keyed by the step size h and a second number w (the platform's
 * gyroscopic rotor speed; 0 for the soil).  map_ring_slot gives the slot that
 * holds (h, w) (*found = 1) or the one to fill for it (the oldest, *found = 0; the caller frees
 * its old contents, fills it and calls map_ring_set, or map_ring_set(.., -1) if it could
 * not).  map_ring_clear forgets every slot (the caller frees their contents). */
typedef struct {
    double h[MAP_CACHE], w[MAP_CACHE];
    size_t count, next;
} MapRing;

SSI_HIDDEN void map_ring_clear(MapRing *r);
SSI_HIDDEN size_t map_ring_slot(MapRing *r, double h, double w, int *found);
SSI_HIDDEN void map_ring_set(MapRing *r, size_t slot, double h, double w);

#endif /* SSI_STEPMAP_H */
