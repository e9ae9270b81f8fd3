/* Dense linear algebra for the native FMUs (see linalg.h). */
#include "linalg.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void la_matmul(size_t m, size_t k, size_t n, const double *A, const double *B, double *C)
{
    size_t i, j, l;
    for (i = 0; i < m; i++) {
        double *c = C + i * n;
        for (j = 0; j < n; j++) c[j] = 0.0;
        for (l = 0; l < k; l++) {
            const double a = A[i * k + l];
            const double *b = B + l * n;
            if (a == 0.0) continue;
            for (j = 0; j < n; j++) c[j] += a * b[j];
        }
    }
}

void la_matvec(size_t m, size_t n, const double *A, const double *x, double *y)
{
    /* four independent partial sums: the products do not wait for each other */
    size_t i, j;
    for (i = 0; i < m; i++) {
        const double *a = A + i * n;
        double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
        for (j = 0; j + 4 <= n; j += 4) {
            s0 += a[j] * x[j];
            s1 += a[j + 1] * x[j + 1];
            s2 += a[j + 2] * x[j + 2];
            s3 += a[j + 3] * x[j + 3];
        }
        for (; j < n; j++) s0 += a[j] * x[j];
        y[i] = (s0 + s1) + (s2 + s3);
    }
}

int la_solve(size_t n, size_t m, double *A, double *B, size_t *piv)
{
    size_t i, j, k;
    for (k = 0; k < n; k++) {
        size_t p = k;
        double big = fabs(A[k * n + k]);
        for (i = k + 1; i < n; i++) {
            if (fabs(A[i * n + k]) > big) {
                big = fabs(A[i * n + k]);
                p = i;
            }
        }
        if (!(big > 0.0)) return -1;
        piv[k] = p;
        if (p != k) {
            for (j = 0; j < n; j++) {
                double t = A[k * n + j]; A[k * n + j] = A[p * n + j]; A[p * n + j] = t;
            }
            for (j = 0; j < m; j++) {
                double t = B[k * m + j]; B[k * m + j] = B[p * m + j]; B[p * m + j] = t;
            }
        }
        for (i = k + 1; i < n; i++) {
            const double f = A[i * n + k] / A[k * n + k];
            if (f == 0.0) continue;
            A[i * n + k] = f;
            for (j = k + 1; j < n; j++) A[i * n + j] -= f * A[k * n + j];
            for (j = 0; j < m; j++) B[i * m + j] -= f * B[k * m + j];
        }
    }
    for (k = n; k-- > 0;) {
        for (j = 0; j < m; j++) {
            double s = B[k * m + j];
            for (i = k + 1; i < n; i++) s -= A[k * n + i] * B[i * m + j];
            B[k * m + j] = s / A[k * n + k];
        }
    }
    return 0;
}

/* round(0.5 log2(x)) for x > 0, ties to even, exactly (frexp: x = f 2^e, f in [0.5, 1)) */
static int half_log2_rounded(double x)
{
    int e;
    const double f = frexp(x, &e);
    const int l = e - 1; /* floor(log2 x) */
    if (f == 0.5) { /* log2 x = l exactly */
        if (l % 2 == 0) return l / 2;
        return ((l - 1) / 2) % 2 == 0 ? (l - 1) / 2 : (l + 1) / 2; /* tie: to even */
    }
    /* log2 x in (l, l + 1) */
    return (l % 2 == 0) ? l / 2 : (l + 1) / 2;
}

/* ceil(log2 x) for x > 1, exactly */
static int ceil_log2(double x)
{
    int e;
    const double f = frexp(x, &e);
    return f == 0.5 ? e - 1 : e;
}

static const double PADE13[14] = {
    64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
    1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
    33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0};
static const double THETA13 = 5.371920351148152;

/* Osborne balancing with powers of 2, as ssi_kernel.lti.balance: Mb = D^-1 M D */
static void balance(size_t n, double *Mb, double *d)
{
    size_t i, j;
    int sweep;
    for (i = 0; i < n; i++) d[i] = 1.0;
    for (sweep = 0; sweep < 50; sweep++) {
        int done = 1;
        for (i = 0; i < n; i++) {
            double c = 0.0, r = 0.0, f;
            for (j = 0; j < n; j++) {
                if (j == i) continue;
                c += fabs(Mb[j * n + i]);
                r += fabs(Mb[i * n + j]);
            }
            if (c == 0.0 || r == 0.0) continue;
            f = ldexp(1.0, half_log2_rounded(r / c));
            if (f != 1.0 && (c * f + r / f) < 0.95 * (c + r)) {
                for (j = 0; j < n; j++) Mb[j * n + i] *= f;
                for (j = 0; j < n; j++) Mb[i * n + j] /= f;
                d[i] *= f;
                done = 0;
            }
        }
        if (done) break;
    }
}

static int expm_pade13(size_t n, const double *M, double *R, double *w)
{
    const size_t nn = n * n;
    double *A = w, *A2 = w + nn, *A4 = w + 2 * nn, *A6 = w + 3 * nn;
    double *U = w + 4 * nn, *V = w + 5 * nn, *T = w + 6 * nn, *S = w + 7 * nn;
    size_t *piv = (size_t *)(w + 8 * nn);
    const double *b = PADE13;
    double norm = 0.0, scale;
    size_t i, j;
    int s = 0, k;
    for (j = 0; j < n; j++) {
        double col = 0.0;
        for (i = 0; i < n; i++) col += fabs(M[i * n + j]);
        if (!(col <= 1e300)) return -2; /* not finite */
        if (col > norm) norm = col;
    }
    if (norm > THETA13) s = ceil_log2(norm / THETA13);
    scale = ldexp(1.0, -s);
    for (i = 0; i < nn; i++) A[i] = M[i] * scale;
    la_matmul(n, n, n, A, A, A2);
    la_matmul(n, n, n, A2, A2, A4);
    la_matmul(n, n, n, A4, A2, A6);
    /* U = A (A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I) */
    for (i = 0; i < nn; i++) T[i] = b[13] * A6[i] + b[11] * A4[i] + b[9] * A2[i];
    la_matmul(n, n, n, A6, T, S);
    for (i = 0; i < nn; i++) S[i] += b[7] * A6[i] + b[5] * A4[i] + b[3] * A2[i];
    for (i = 0; i < n; i++) S[i * n + i] += b[1];
    la_matmul(n, n, n, A, S, U);
    /* V = A6 (b12 A6 + b10 A4 + b8 A2) + b6 A6 + b4 A4 + b2 A2 + b0 I */
    for (i = 0; i < nn; i++) T[i] = b[12] * A6[i] + b[10] * A4[i] + b[8] * A2[i];
    la_matmul(n, n, n, A6, T, V);
    for (i = 0; i < nn; i++) V[i] += b[6] * A6[i] + b[4] * A4[i] + b[2] * A2[i];
    for (i = 0; i < n; i++) V[i * n + i] += b[0];
    /* (V - U) R = (V + U) */
    for (i = 0; i < nn; i++) {
        T[i] = V[i] - U[i];
        R[i] = V[i] + U[i];
    }
    if (la_solve(n, n, T, R, piv) != 0) return -2;
    for (k = 0; k < s; k++) {
        la_matmul(n, n, n, R, R, T);
        memcpy(R, T, nn * sizeof(double));
    }
    return 0;
}

int la_expm_balanced(size_t n, const double *M, double *E)
{
    const size_t nn = n * n;
    double *Mb, *d, *w;
    size_t i, j;
    int rc;
    if (n == 0) return 0;
    Mb = (double *)malloc(nn * sizeof(double));
    d = (double *)malloc(n * sizeof(double));
    w = (double *)calloc(8 * nn + n + 1, sizeof(double)); /* + pivots (size_t fits a double) */
    if (!Mb || !d || !w) {
        free(Mb); free(d); free(w);
        return -1;
    }
    memcpy(Mb, M, nn * sizeof(double));
    balance(n, Mb, d);
    rc = expm_pade13(n, Mb, E, w);
    if (rc == 0) {
        for (i = 0; i < n; i++)
            for (j = 0; j < n; j++) E[i * n + j] = d[i] * E[i * n + j] / d[j];
    }
    free(Mb); free(d); free(w);
    return rc;
}
