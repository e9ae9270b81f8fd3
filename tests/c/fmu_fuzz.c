/* A fuzzing FMI 2.0 host: random call sequences against one FMU binary.
 *
 * usage: fmu_fuzz LIBRARY GUID RESOURCE_URI NVARS NX SEED SEQUENCES CALLS
 *
 * NVARS: the FMU's number of model variables (value references 0 .. NVARS-1), NX: its
 * continuous states.  Each of SEQUENCES sequences instantiates one to three instances
 * (Model Exchange or Co-Simulation, now and then with a wrong GUID or URI) and makes
 * CALLS random calls among all 44 fmi2 functions on them: random value references (in
 * and out of range), sizes, NULL arrays, NaN/Inf/huge values, huge, tiny, zero, negative
 * and NaN step sizes and times, FMU states taken from one instance and given to another,
 * serialized buffers truncated or corrupted, states freed in between; then it frees
 * everything.  The host itself stays within its buffers (the sizes it passes never exceed
 * what it allocated), so anything AddressSanitizer, UBSan or LeakSanitizer report is the
 * FMU's.  Prints "calls N statuses OK W D E F other" at the end; exit 0 unless a call
 * returned a status outside the enumeration or the final legal run failed.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define MAXN 64      /* array sizes the host allocates */
#define MAXINST 3    /* instances alive at once */
#define MAXSTATES 8  /* FMU states held at once */

static unsigned long long rng_state;
static unsigned rnd(void) /* xorshift64* */
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (unsigned)((rng_state * 2685821657736338717ULL) >> 32);
}
static unsigned pick(unsigned n) { return n ? rnd() % n : 0; }
static double uniform(void) { return (double)rnd() / 4294967296.0; }

static double random_value(void)
{
    switch (pick(10)) {
    case 0: return NAN;
    case 1: return pick(2) ? INFINITY : -INFINITY;
    case 2: return pick(2) ? 1e300 : -1e300;
    case 3: return 1e-300;
    case 4: return 0.0;
    default: return (uniform() - 0.5) * pow(10.0, (double)pick(12) - 6.0);
    }
}

static double random_step(void)
{
    static const double h[] = {1e-3, 1e-3, 1e-3, 5e-4, 0.0, -1e-3, 1e300, 1e-300, 2e-3};
    const unsigned k = pick(10);
    return k < 9 ? h[k] : NAN;
}

static long n_logged = 0;
static void logger_(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                    fmi2String category, fmi2String message, ...)
{
    (void)env; (void)name; (void)status; (void)category; (void)message;
    n_logged++;
}

#define FN(name) static name##TYPE *name;
#define LOAD(name)                                                      \
    name = (name##TYPE *)dlsym(lib, #name);                             \
    if (!name) {                                                        \
        fprintf(stderr, "missing %s\n", #name);                         \
        return 2;                                                       \
    }
#define ALL(X)                                                                              \
    X(fmi2GetTypesPlatform) X(fmi2GetVersion) X(fmi2SetDebugLogging) X(fmi2Instantiate)      \
    X(fmi2FreeInstance) X(fmi2SetupExperiment) X(fmi2EnterInitializationMode)                \
    X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) X(fmi2GetReal)              \
    X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) X(fmi2SetReal) X(fmi2SetInteger)   \
    X(fmi2SetBoolean) X(fmi2SetString) X(fmi2GetFMUstate) X(fmi2SetFMUstate)                \
    X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate)              \
    X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative) X(fmi2EnterEventMode)        \
    X(fmi2NewDiscreteStates) X(fmi2EnterContinuousTimeMode) X(fmi2CompletedIntegratorStep)  \
    X(fmi2SetTime) X(fmi2SetContinuousStates) X(fmi2GetDerivatives)                         \
    X(fmi2GetEventIndicators) X(fmi2GetContinuousStates)                                    \
    X(fmi2GetNominalsOfContinuousStates) X(fmi2SetRealInputDerivatives)                     \
    X(fmi2GetRealOutputDerivatives) X(fmi2DoStep) X(fmi2CancelStep) X(fmi2GetStatus)        \
    X(fmi2GetRealStatus) X(fmi2GetIntegerStatus) X(fmi2GetBooleanStatus)                    \
    X(fmi2GetStringStatus)
ALL(FN)

static long counts[6];
static void count(fmi2Status s)
{
    counts[(unsigned)s <= fmi2Pending ? (unsigned)s : 5]++;
}

typedef struct {
    fmi2Component c;
    double t; /* the time of its last accepted step */
} Inst;

static unsigned nvars, nx;
static const char *guid, *uri;
static const fmi2CallbackFunctions callbacks = {logger_, calloc, free, NULL, NULL};
static fmi2FMUstate states[MAXSTATES];
static fmi2Component owner[MAXSTATES]; /* the instance that made each state */

static unsigned random_vr(void)
{
    switch (pick(12)) {
    case 0: return nvars + pick(4);
    case 1: return 0xFFFFFFFFu;
    default: return pick(nvars);
    }
}

static size_t random_count(size_t n)
{
    switch (pick(10)) {
    case 0: return 0;
    case 1: return n + 1 + pick(3);
    case 2: return n ? n - 1 : 0;
    default: return n;
    }
}

static fmi2Component instantiate(void)
{
    const int type = (int)pick(2);
    const unsigned k = pick(20);
    return fmi2Instantiate(k == 0 ? "" : "fuzz", (fmi2Type)type,
                           k == 1 ? "{not-the-guid}" : guid,
                           k == 2 ? "http://example.org/r" : k == 3 ? NULL : uri,
                           &callbacks, fmi2False, (fmi2Boolean)pick(2));
}

static void free_states_of(fmi2Component c, fmi2Component any)
{
    int k;
    for (k = 0; k < MAXSTATES; k++)
        if (states[k] && (c == NULL || owner[k] == c)) {
            count(fmi2FreeFMUstate(any, &states[k]));
            states[k] = NULL;
        }
}

static void one_call(Inst *in, Inst *all, int ninst)
{
    fmi2Component c = in->c;
    fmi2ValueReference vr[MAXN];
    double val[MAXN], out[MAXN];
    fmi2Integer ival[MAXN];
    fmi2Boolean bval[MAXN];
    fmi2String sval[MAXN];
    fmi2Byte bytes[4096];
    size_t n = pick(8), i;
    const int nulls = pick(12) == 0;
    for (i = 0; i < MAXN; i++) {
        vr[i] = random_vr();
        val[i] = random_value();
        ival[i] = (fmi2Integer)rnd();
        bval[i] = (fmi2Boolean)pick(2);
        sval[i] = "x";
    }
    switch (pick(40)) {
    case 0: count(fmi2SetupExperiment(c, pick(2), random_value(), pick(4) ? 0.0 : random_value(),
                                      pick(2), random_value())); break;
    case 1: count(fmi2EnterInitializationMode(c)); break;
    case 2: case 3: count(fmi2ExitInitializationMode(c)); break;
    case 4: count(fmi2Terminate(c)); break;
    case 5: if (pick(4) == 0) { count(fmi2Reset(c)); in->t = 0.0; } break;
    case 6: count(fmi2GetReal(c, nulls ? NULL : vr, n, nulls && pick(2) ? NULL : out)); break;
    case 7: case 8: count(fmi2SetReal(c, nulls ? NULL : vr, n, nulls ? NULL : val)); break;
    case 9: count(fmi2GetInteger(c, vr, n, ival)); break;
    case 10: count(fmi2SetInteger(c, vr, n, ival)); break;
    case 11: count(pick(2) ? fmi2GetBoolean(c, vr, n, bval) : fmi2SetBoolean(c, vr, n, bval)); break;
    case 12: count(pick(2) ? fmi2GetString(c, vr, n, sval) : fmi2SetString(c, vr, n, sval)); break;
    case 13: { /* a state of this instance */
        const int k = (int)pick(MAXSTATES);
        fmi2Status s = fmi2GetFMUstate(c, &states[k]);
        count(s);
        if (s == fmi2OK) owner[k] = c;
        break;
    }
    case 14: case 15: { /* a state, perhaps another instance's, or a foreign block */
        const int k = (int)pick(MAXSTATES);
        static double foreign[16];
        count(fmi2SetFMUstate(c, pick(6) == 0 ? (fmi2FMUstate)foreign : states[k]));
        break;
    }
    case 16: { /* serialize a state, deserialize it whole, truncated or corrupted */
        const int k = (int)pick(MAXSTATES);
        size_t size = 0;
        fmi2FMUstate back = NULL;
        memset(bytes, 0, sizeof bytes); /* a refused serialization leaves them as they were */
        if (!states[k]) break;
        count(fmi2SerializedFMUstateSize(c, states[k], &size));
        if (size == 0 || size > sizeof bytes) break;
        count(fmi2SerializeFMUstate(c, states[k], bytes, pick(5) == 0 ? size - 1 : size));
        if (pick(3) == 0) bytes[pick((unsigned)size)] ^= (fmi2Byte)(1 + pick(255));
        count(fmi2DeSerializeFMUstate(c, bytes, pick(4) == 0 ? size - pick((unsigned)size) : size,
                                      &back));
        if (back) {
            count(fmi2SetFMUstate(c, back));
            count(fmi2FreeFMUstate(c, &back));
        }
        break;
    }
    case 17: { /* free a state: with its own instance or another */
        const int k = (int)pick(MAXSTATES);
        if (states[k]) {
            count(fmi2FreeFMUstate(all[pick((unsigned)ninst)].c, &states[k]));
            states[k] = NULL;
        } else {
            count(fmi2FreeFMUstate(c, NULL));
        }
        break;
    }
    case 18: {
        size_t nu = pick(5), nk = pick(5);
        count(fmi2GetDirectionalDerivative(c, nulls ? NULL : vr, nu, vr + 8, nk,
                                           nulls ? NULL : val, out));
        break;
    }
    case 19: count(fmi2EnterEventMode(c)); break;
    case 20: {
        fmi2EventInfo info;
        count(fmi2NewDiscreteStates(c, nulls ? NULL : &info));
        break;
    }
    case 21: count(fmi2EnterContinuousTimeMode(c)); break;
    case 22: {
        fmi2Boolean a, b;
        count(fmi2CompletedIntegratorStep(c, pick(2), nulls ? NULL : &a, &b));
        break;
    }
    case 23: count(fmi2SetTime(c, pick(3) ? uniform() : random_value())); break;
    case 24: {
        const size_t m = random_count(nx);
        if (m <= MAXN) count(fmi2SetContinuousStates(c, nulls ? NULL : val, m));
        break;
    }
    case 25: case 26: {
        const size_t m = random_count(nx);
        if (m <= MAXN) {
            switch (pick(3)) {
            case 0: count(fmi2GetDerivatives(c, nulls ? NULL : out, m)); break;
            case 1: count(fmi2GetContinuousStates(c, nulls ? NULL : out, m)); break;
            default: count(fmi2GetNominalsOfContinuousStates(c, nulls ? NULL : out, m)); break;
            }
        }
        break;
    }
    case 27: count(fmi2GetEventIndicators(c, out, pick(3))); break;
    case 28: {
        fmi2Integer order[MAXN];
        for (i = 0; i < MAXN; i++) order[i] = (fmi2Integer)pick(5) - 1;
        count(fmi2SetRealInputDerivatives(c, vr, n, nulls ? NULL : order, val));
        break;
    }
    case 29: {
        fmi2Integer order[MAXN] = {1};
        count(fmi2GetRealOutputDerivatives(c, vr, n, order, out));
        break;
    }
    case 30: case 31: case 32: case 33: { /* steps, mostly legal */
        const double h = random_step();
        const double t = pick(8) ? in->t : random_value();
        fmi2Status s = fmi2DoStep(c, t, h, pick(2));
        count(s);
        if (s == fmi2OK) in->t += h;
        break;
    }
    case 34: count(fmi2CancelStep(c)); break;
    case 35: {
        fmi2Status st;
        fmi2Real r;
        fmi2Integer k;
        fmi2Boolean b;
        fmi2String str;
        const fmi2StatusKind kind = (fmi2StatusKind)pick(5);
        switch (pick(5)) {
        case 0: count(fmi2GetStatus(c, kind, &st)); break;
        case 1: count(fmi2GetRealStatus(c, kind, nulls ? NULL : &r)); break;
        case 2: count(fmi2GetIntegerStatus(c, kind, &k)); break;
        case 3: count(fmi2GetBooleanStatus(c, kind, nulls ? NULL : &b)); break;
        default: count(fmi2GetStringStatus(c, kind, &str)); break;
        }
        break;
    }
    case 36: count(fmi2SetDebugLogging(c, pick(2), 0, NULL)); break;
    default: { /* a legal path forward, so that the deeper states are reached */
        count(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        count(fmi2EnterInitializationMode(c));
        count(fmi2ExitInitializationMode(c));
        if (pick(2)) count(fmi2EnterContinuousTimeMode(c));
        break;
    }
    }
}

int main(int argc, char **argv)
{
    void *lib;
    long seq, nseq, ncalls, k;
    if (argc < 9) {
        fprintf(stderr, "usage: %s LIBRARY GUID URI NVARS NX SEED SEQUENCES CALLS\n", argv[0]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    ALL(LOAD)
    guid = argv[2];
    uri = argv[3];
    nvars = (unsigned)strtoul(argv[4], NULL, 10);
    nx = (unsigned)strtoul(argv[5], NULL, 10);
    rng_state = strtoull(argv[6], NULL, 10) * 2654435761ULL + 88172645463325252ULL;
    nseq = strtol(argv[7], NULL, 10);
    ncalls = strtol(argv[8], NULL, 10);
    if (nx > MAXN) {
        fprintf(stderr, "NX %u above the host's %d\n", nx, MAXN);
        return 2;
    }
    (void)fmi2GetTypesPlatform();
    (void)fmi2GetVersion();
    for (seq = 0; seq < nseq; seq++) {
        Inst all[MAXINST];
        int ninst = 0, j;
        const int want = 1 + (int)pick(MAXINST);
        while (ninst < want) {
            fmi2Component c = instantiate();
            if (c) {
                all[ninst].c = c;
                all[ninst].t = 0.0;
                ninst++;
            } else if (pick(2)) {
                break; /* a refused instantiation: go on with the ones there are */
            }
        }
        if (ninst == 0) continue;
        for (k = 0; k < ncalls; k++) {
            const int j0 = (int)pick((unsigned)ninst);
            one_call(&all[j0], all, ninst);
            if (pick(200) == 0) { /* free an instance and its states, make another */
                free_states_of(all[j0].c, all[j0].c);
                fmi2FreeInstance(all[j0].c);
                all[j0].c = NULL;
                while (!all[j0].c) all[j0].c = instantiate();
                all[j0].t = 0.0;
            }
        }
        free_states_of(NULL, all[0].c);
        for (j = 0; j < ninst; j++) fmi2FreeInstance(all[j].c);
    }
    fmi2FreeInstance(NULL);
    {   /* after all that, a legal Co-Simulation run still works */
        fmi2Component c = fmi2Instantiate("final", fmi2CoSimulation, guid, uri, &callbacks,
                                          fmi2False, fmi2False);
        int bad = !c;
        if (c) {
            bad |= fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK;
            bad |= fmi2EnterInitializationMode(c) != fmi2OK;
            bad |= fmi2ExitInitializationMode(c) != fmi2OK;
            for (k = 0; k < 10; k++) bad |= fmi2DoStep(c, 1e-3 * (double)k, 1e-3, fmi2True) != fmi2OK;
            bad |= fmi2Terminate(c) != fmi2OK;
            fmi2FreeInstance(c);
        }
        printf("calls %ld statuses OK %ld W %ld D %ld E %ld F %ld other %ld logged %ld final %s\n",
               counts[0] + counts[1] + counts[2] + counts[3] + counts[4] + counts[5], counts[0],
               counts[1], counts[2], counts[3], counts[4], counts[5], n_logged,
               bad ? "FAILED" : "ok");
        dlclose(lib);
        return (bad || counts[4] || counts[5]) ? 1 : 0;
    }
}
