/* A bare FMI 2.0 co-simulation host for the tests: no Python in the process.
 *
 *   fmu_host LIBRARY GUID RESOURCE_URI MODE [args]
 *
 * MODE harmonic W H STEPS Q1 .. Qn (n <= 6) : drive the soil FMU with q = Q cos(W t) (q, v the
 *     sinusoid's values at the step start, a, j those of the cubic Hermite interpolant of
 *     its values and rates at both ends of the step) and print
 *     "t f1 .. fn" at every step start, then "maps: <lines of /proc/self/maps with
 *     python>" (none expected).
 * MODE misuse [N] : call the soil FMU of N ports (default 3) wrongly (doStep before initialization, h <= 0, NaN input,
 *     a communication point that is not the FMU's time, two NaN inputs of which one is
 *     then fixed, value reference out of range, setReal on an output, a null array) and
 *     print each status, then the force after a state rollback and a step, then a step
 *     that would overflow the state (refused; with the input set back, the force is the one
 *     before it); the
 *     instance must answer every later call.
 * MODE steps H N VR_SET VALUE VR_OUT... : initialize, set VR_SET to VALUE, take N steps of
 *     H and print "t out..." after each; then try to set VR_SET = 0 again (a fixed
 *     parameter must be refused after initialization) and print that status.
 * MODE instantiate : instantiate with the given URI and GUID, print the status.
 *
 * Environment (both optional):
 *   FMU_HOST_LOCALE=NAME  setlocale(LC_ALL, NAME) first, as a GUI host does with the
 *       user's locale (de_DE.UTF-8: a decimal comma); the host reads its own numeric
 *       arguments with a '.' whatever the locale, and prints with the locale's separator.
 *   FMU_HOST_PRELOAD="LIBRARY|GUID|URI"  load that FMU first with RTLD_GLOBAL, instantiate
 *       it and take one step, then load LIBRARY with RTLD_GLOBAL too: the symbols of the
 *       first are then global and must not capture the second's internal calls.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static int n_errors_logged = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list ap;
    (void)env; (void)category;
    if (status >= fmi2Error) n_errors_logged++;
    fprintf(stderr, "[%s %d] ", name, (int)status);
    va_start(ap, message);
    vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}

#define LOAD(name) \
    name##TYPE *name = (name##TYPE *)dlsym(lib, #name); \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 2; }

static void print_python_maps(void)
{
    FILE *f = fopen("/proc/self/maps", "r");
    char line[1024];
    int found = 0;
    if (!f) return;
    while (fgets(line, sizeof line, f))
        if (strstr(line, "python") || strstr(line, "libpython")) {
            printf("maps: %s", line);
            found = 1;
        }
    if (!found) printf("maps: none\n");
    fclose(f);
}

/* a number written with '.', whatever the locale's decimal separator */
static double num(const char *s)
{
    char buf[64];
    const char dp = localeconv()->decimal_point[0];
    size_t i;
    for (i = 0; s[i] && i + 1 < sizeof buf; i++) buf[i] = s[i] == '.' ? dp : s[i];
    buf[i] = '\0';
    return strtod(buf, NULL);
}

/* FMU_HOST_PRELOAD: load, instantiate and step another FMU first, with RTLD_GLOBAL */
static int preload(const char *spec, fmi2CallbackFunctions *cb, void **keep, fmi2Component *inst)
{
    char buf[8192], *guid, *uri;
    void *lib;
    if (strlen(spec) >= sizeof buf) return 2;
    strcpy(buf, spec);
    guid = strchr(buf, '|');
    uri = guid ? strchr(guid + 1, '|') : NULL;
    if (!uri) return 2;
    *guid++ = '\0';
    *uri++ = '\0';
    lib = dlopen(buf, RTLD_NOW | RTLD_GLOBAL);
    if (!lib) {
        fprintf(stderr, "dlopen (preload): %s\n", dlerror());
        return 2;
    }
    {
        LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
        LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep)
        fmi2Component c = fmi2Instantiate("preloaded", fmi2CoSimulation, guid, uri, cb, fmi2False,
                                          fmi2False);
        if (!c || fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) ||
            fmi2EnterInitializationMode(c) || fmi2ExitInitializationMode(c) ||
            fmi2DoStep(c, 0.0, 1e-3, fmi2True)) {
            fprintf(stderr, "the preloaded FMU failed\n");
            return 3;
        }
        printf("preloaded: ok\n");
        *inst = c;
    }
    *keep = lib;
    return 0;
}

int main(int argc, char **argv)
{
    void *lib, *pre = NULL;
    fmi2Component pre_c = NULL;
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    const char *loc = getenv("FMU_HOST_LOCALE"), *spec = getenv("FMU_HOST_PRELOAD");
    if (argc < 5) {
        fprintf(stderr, "usage: fmu_host LIBRARY GUID RESOURCE_URI MODE ...\n");
        return 2;
    }
    if (loc) {
        if (!setlocale(LC_ALL, loc)) {
            fprintf(stderr, "locale %s is not available\n", loc);
            return 2;
        }
        printf("decimal point: %s\n", localeconv()->decimal_point);
    }
    if (spec) {
        const int rc = preload(spec, &cb, &pre, &pre_c);
        if (rc) return rc;
    }
    lib = dlopen(argv[1], RTLD_NOW | (spec ? RTLD_GLOBAL : RTLD_LOCAL));
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    {
        LOAD(fmi2Instantiate) LOAD(fmi2FreeInstance) LOAD(fmi2SetupExperiment)
        LOAD(fmi2EnterInitializationMode) LOAD(fmi2ExitInitializationMode) LOAD(fmi2DoStep)
        LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2Terminate) LOAD(fmi2GetFMUstate)
        LOAD(fmi2SetFMUstate) LOAD(fmi2FreeFMUstate) LOAD(fmi2SerializedFMUstateSize)
        LOAD(fmi2SerializeFMUstate)
        c = fmi2Instantiate("host", fmi2CoSimulation, argv[2], argv[3], &cb, fmi2False, fmi2False);
        if (strcmp(argv[4], "instantiate") == 0) {
            printf("instantiate: %s\n", c ? "ok" : "null");
            if (c) fmi2FreeInstance(c);
            dlclose(lib);
            return 0;
        }
        if (!c) {
            fprintf(stderr, "instantiation failed\n");
            return 3;
        }
        if (strcmp(argv[4], "harmonic") == 0) {
            const double W = num(argv[5]), h = num(argv[6]);
            const int steps = atoi(argv[7]);
            const int n = argc - 8;
            fmi2ValueReference vr_in[24], vr_out[6];
            double Q[6], in[24], out[6];
            int i, k;
            if (n < 1 || n > 6) return 2;
            for (i = 0; i < n; i++) Q[i] = num(argv[8 + i]);
            for (i = 0; i < 4 * n; i++) vr_in[i] = (fmi2ValueReference)i;
            for (i = 0; i < n; i++) vr_out[i] = (fmi2ValueReference)(4 * n + i); /* f */
            if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) ||
                fmi2EnterInitializationMode(c) || fmi2ExitInitializationMode(c))
                return 4;
            for (k = 0; k <= steps; k++) {
                const double t = k * h, cw = cos(W * t), sw = sin(W * t);
                const double cw1 = cos(W * (t + h)), sw1 = sin(W * (t + h));
                for (i = 0; i < n; i++) { /* q = Q cos(Wt): Hermite cubic over the step */
                    const double y0 = Q[i] * cw, dy0 = -Q[i] * W * sw;
                    const double y1 = Q[i] * cw1, dy1 = -Q[i] * W * sw1;
                    const double c3 = (6.0 * h * (dy0 + dy1) - 12.0 * (y1 - y0)) / (h * h * h);
                    in[i] = y0;
                    in[n + i] = dy0;
                    in[2 * n + i] = (dy1 - dy0) / h - 0.5 * c3 * h;
                    in[3 * n + i] = c3;
                }
                if (fmi2SetReal(c, vr_in, (size_t)(4 * n), in)) return 5;
                if (fmi2GetReal(c, vr_out, (size_t)n, out)) return 5;
                printf("%.17g", t);
                for (i = 0; i < n; i++) printf(" %.17g", out[i]);
                printf("\n");
                if (k < steps && fmi2DoStep(c, t, h, fmi2True)) return 6;
            }
            print_python_maps();
        } else if (strcmp(argv[4], "steps") == 0 && argc >= 10) {
            const double h = num(argv[5]), value = num(argv[8]);
            const int steps = atoi(argv[6]), nout = argc - 9;
            fmi2ValueReference vs = (fmi2ValueReference)atoi(argv[7]), vo[16];
            double out[16], zero = 0.0;
            int i, k;
            if (nout > 16) return 2;
            for (i = 0; i < nout; i++) vo[i] = (fmi2ValueReference)atoi(argv[9 + i]);
            if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) ||
                fmi2EnterInitializationMode(c) || fmi2SetReal(c, &vs, 1, &value) ||
                fmi2ExitInitializationMode(c))
                return 4;
            for (k = 0; k < steps; k++) {
                if (fmi2DoStep(c, k * h, h, fmi2True) || fmi2GetReal(c, vo, (size_t)nout, out))
                    return 6;
                printf("%.17g", (k + 1) * h);
                for (i = 0; i < nout; i++) printf(" %.17g", out[i]);
                printf("\n");
            }
            printf("set after init: %d\n", (int)fmi2SetReal(c, &vs, 1, &zero));
            print_python_maps();
        } else if (strcmp(argv[4], "misuse") == 0) {
            /* the soil's first force output follows its 4 n inputs (n ports, default 3) */
            const int n_ports = argc > 5 ? atoi(argv[5]) : 3;
            fmi2ValueReference vr0 = 0, bad = 99999, out_vr = (fmi2ValueReference)(4 * n_ports);
            double v = 1.0, nan = NAN, got = 0.0, zero_ = 0.0;
            fmi2FMUstate st = NULL;
            printf("doStep before init: %d\n", (int)fmi2DoStep(c, 0.0, 1e-3, fmi2True));
            fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
            fmi2EnterInitializationMode(c);
            printf("exit init: %d\n", (int)fmi2ExitInitializationMode(c));
            printf("h = 0: %d\n", (int)fmi2DoStep(c, 0.0, 0.0, fmi2True));
            printf("h < 0: %d\n", (int)fmi2DoStep(c, 0.0, -1e-3, fmi2True));
            printf("h = nan: %d\n", (int)fmi2DoStep(c, 0.0, nan, fmi2True));
            printf("nan input: %d\n", (int)fmi2SetReal(c, &vr0, 1, &nan));
            printf("step after nan: %d\n", (int)fmi2DoStep(c, 0.0, 1e-3, fmi2True));
            printf("finite input: %d\n", (int)fmi2SetReal(c, &vr0, 1, &v));
            printf("wrong communication point: %d\n", (int)fmi2DoStep(c, 0.5, 1e-3, fmi2True));
            {
                const fmi2ValueReference two[2] = {0, 1};
                const double nans[2] = {NAN, NAN};
                printf("two nan inputs: %d\n", (int)fmi2SetReal(c, two, 2, nans));
                printf("one set finite: %d\n", (int)fmi2SetReal(c, &two[0], 1, &v));
                printf("step with one nan left: %d\n", (int)fmi2DoStep(c, 0.0, 1e-3, fmi2True));
                printf("other set finite: %d\n", (int)fmi2SetReal(c, &two[1], 1, &zero_));
            }
            printf("vr out of range get: %d\n", (int)fmi2GetReal(c, &bad, 1, &got));
            printf("vr out of range set: %d\n", (int)fmi2SetReal(c, &bad, 1, &v));
            printf("set output: %d\n", (int)fmi2SetReal(c, &out_vr, 1, &v));
            printf("null array: %d\n", (int)fmi2GetReal(c, &vr0, 1, NULL));
            printf("get state: %d\n", (int)fmi2GetFMUstate(c, &st));
            printf("step: %d\n", (int)fmi2DoStep(c, 0.0, 1e-3, fmi2True));
            printf("set state: %d\n", (int)fmi2SetFMUstate(c, st));
            printf("free state: %d\n", (int)fmi2FreeFMUstate(c, &st));
            printf("step: %d\n", (int)fmi2DoStep(c, 0.0, 1e-3, fmi2True));
            {
                const int status = (int)fmi2GetReal(c, &out_vr, 1, &got);
                printf("get: %d %.17g\n", status, got);
            }
            {   /* a finite input that overflows the state: refused, nothing changed (the
                 * serialized state before and after is the same), the outputs refused until
                 * a step succeeds */
                const double huge = 1e300;
                double after = 0.0;
                int status;
                fmi2FMUstate s0 = NULL, s1 = NULL;
                size_t n0 = 0, n1 = 0;
                static fmi2Byte b0[1 << 16], b1[1 << 16];
                fmi2GetFMUstate(c, &s0);
                fmi2SerializedFMUstateSize(c, s0, &n0);
                printf("huge input: %d\n", (int)fmi2SetReal(c, &vr0, 1, &huge));
                printf("overflowing step: %d\n", (int)fmi2DoStep(c, 1e-3, 1e-3, fmi2True));
                printf("input restored: %d\n", (int)fmi2SetReal(c, &vr0, 1, &v));
                status = (int)fmi2GetReal(c, &out_vr, 1, &after);
                printf("get after refusal: %d\n", status);
                fmi2GetFMUstate(c, &s1);
                fmi2SerializedFMUstateSize(c, s1, &n1);
                printf("state unchanged by the refusal: %d\n", n0 == n1 && n0 <= sizeof b0 &&
                       fmi2SerializeFMUstate(c, s0, b0, n0) == fmi2OK &&
                       fmi2SerializeFMUstate(c, s1, b1, n1) == fmi2OK && memcmp(b0, b1, n0) == 0);
                fmi2FreeFMUstate(c, &s0);
                fmi2FreeFMUstate(c, &s1);
                printf("step after refusal: %d\n", (int)fmi2DoStep(c, 1e-3, 1e-3, fmi2True));
                status = (int)fmi2GetReal(c, &out_vr, 1, &after);
                printf("get after the next step: %d %.17g\n", status, after);
            }
            printf("terminate: %d\n", (int)fmi2Terminate(c));
            printf("step after terminate: %d\n", (int)fmi2DoStep(c, 2e-3, 1e-3, fmi2True));
            printf("errors logged: %d\n", n_errors_logged);
        }
        fmi2FreeInstance(c);
    }
    dlclose(lib);
    if (pre) {
        fmi2FreeInstanceTYPE *free_pre = (fmi2FreeInstanceTYPE *)dlsym(pre, "fmi2FreeInstance");
        if (free_pre && pre_c) free_pre(pre_c);
        dlclose(pre);
    }
    return 0;
}
