/* The exchange loop of the energy-conserving projection coupling (cosim.master.
 * algorithms.ecp), in C: m communication steps of a soil FMU and a platform FMU through
 * their fmi2GetReal, fmi2SetReal and fmi2DoStep, the same calls in the same order and on
 * the same buffers as the Python chunk loop (_EcpFast.run), without a Python call per
 * FMI call.  The master loads it with ctypes; without a C compiler the Python loop runs.
 *
 * Per step i (t = times[i]):
 *   soil    fmi2GetReal(s_vr)          -> S[i]            (f, m, dm, pf, work)
 *   platform fmi2SetReal(proj_vr)      <- S[i][3n .. 6n)  (pf)
 *   platform fmi2DoStep(t, h)
 *   platform fmi2GetReal(p_vr)         -> Q[i]            (pv, q, v, fr, omega_r, psi)
 *   B[n .. 4n) = Q[i][0 .. 3n)                            (d = pv)
 *   soil    fmi2SetReal(in_vr)         <- B               ([q_n, d])
 *   soil    fmi2DoStep(t, h)
 *   B[0 .. n) = Q[i][3n .. 4n)                            (q_(n+1))
 * Any status other than fmi2OK stops the loop, as in the Python loop.
 */
#include <stddef.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#if defined(_WIN32)
#define ECP_EXPORT __declspec(dllexport)
#elif defined(__GNUC__)
#define ECP_EXPORT __attribute__((visibility("default")))
#else
#define ECP_EXPORT
#endif

/* Returns the steps done (m: all); *failed names the call that stopped it: 0 none,
 * 1 the soil's fmi2GetReal, 2 the platform's calls, 3 the soil's fmi2SetReal/DoStep. */
ECP_EXPORT int ecp_loop(fmi2GetRealTYPE *s_get, fmi2SetRealTYPE *s_set,
                        fmi2DoStepTYPE *s_step, fmi2Component sc,
                        fmi2SetRealTYPE *p_set, fmi2DoStepTYPE *p_step,
                        fmi2GetRealTYPE *p_get, fmi2Component pc,
                        const fmi2ValueReference *s_vr, size_t s_n,
                        const fmi2ValueReference *proj_vr,
                        const fmi2ValueReference *p_vr, size_t p_n,
                        const fmi2ValueReference *in_vr, size_t n,
                        fmi2Real *S, fmi2Real *Q, fmi2Real *B, const fmi2Real *times,
                        fmi2Real h, int m, int *failed);

ECP_EXPORT int ecp_loop(fmi2GetRealTYPE *s_get, fmi2SetRealTYPE *s_set,
                        fmi2DoStepTYPE *s_step, fmi2Component sc,
                        fmi2SetRealTYPE *p_set, fmi2DoStepTYPE *p_step,
                        fmi2GetRealTYPE *p_get, fmi2Component pc,
                        const fmi2ValueReference *s_vr, size_t s_n,
                        const fmi2ValueReference *proj_vr,
                        const fmi2ValueReference *p_vr, size_t p_n,
                        const fmi2ValueReference *in_vr, size_t n,
                        fmi2Real *S, fmi2Real *Q, fmi2Real *B, const fmi2Real *times,
                        fmi2Real h, int m, int *failed) {
    const size_t n3 = 3 * n, n4 = 4 * n;
    int i;
    *failed = 0;
    for (i = 0; i < m; i++) {
        fmi2Real *srow = S + (size_t)i * s_n, *qrow = Q + (size_t)i * p_n;
        const fmi2Real t = times[i];
        if (s_get(sc, s_vr, s_n, srow) != fmi2OK) {
            *failed = 1;
            return i;
        }
        if (p_set(pc, proj_vr, n3, srow + n3) != fmi2OK
            || p_step(pc, t, h, fmi2True) != fmi2OK
            || p_get(pc, p_vr, p_n, qrow) != fmi2OK) {
            *failed = 2;
            return i;
        }
        memcpy(B + n, qrow, n3 * sizeof(fmi2Real));
        if (s_set(sc, in_vr, n4, B) != fmi2OK || s_step(sc, t, h, fmi2True) != fmi2OK) {
            *failed = 3;
            return i;
        }
        memcpy(B, qrow + n3, n * sizeof(fmi2Real));
    }
    return m;
}
