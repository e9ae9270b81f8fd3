/* Dense linear algebra for the native FMUs: row-major double matrices, C99, libc only.
 *
 * The matrix exponential is the scaling-and-squaring Pade(13) algorithm of Higham
 * (SIAM J. Matrix Anal. Appl. 26 (2005) 1179-1193) applied after a diagonal balancing by
 * powers of 2 (Osborne), the same algorithm as ssi_kernel/lti.py, so that the native and
 * the Python FMUs agree to round-off.
 */
#ifndef SSI_LINALG_H
#define SSI_LINALG_H

#include <stddef.h>

#include "model.h"

/* C (m x n) = A (m x k) B (k x n); C must not alias A or B. */
SSI_HIDDEN void la_matmul(size_t m, size_t k, size_t n, const double *A, const double *B, double *C);

/* y (m) = A (m x n) x (n). */
SSI_HIDDEN void la_matvec(size_t m, size_t n, const double *A, const double *x, double *y);

/* Solve A X = B for X (A n x n, B n x m, overwritten by X), LU with partial pivoting.
 * A is overwritten by its factors; piv is an n-vector of workspace.
 * Returns 0, or -1 if A is singular. */
SSI_HIDDEN int la_solve(size_t n, size_t m, double *A, double *B, size_t *piv);

/* E = exp(M) for M n x n with balancing (E = D exp(D^-1 M D) D^-1).
 * Returns 0, -1 on allocation failure, -2 if the Pade denominator is singular or
 * M is not finite. */
SSI_HIDDEN int la_expm_balanced(size_t n, const double *M, double *E);

#endif
