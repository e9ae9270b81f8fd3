/* FMI 2.0 core of the native FMUs: every fmi2 function, for Model Exchange and
 * Co-Simulation, over the model interface of model.h (one model per binary).
 *
 * The core owns the instance: the callbacks and the instance name, the life-cycle phase,
 * the time, the resource location (file: URIs of every form FMI 2.0 allows, with percent
 * encoding) and the GUID check against the one in the resources.  Misuse (a call in the
 * wrong phase, a value reference out of range, a non-positive step, a non-finite value, a
 * wrong GUID) is logged with status error and answered with fmi2Error; the instance is
 * left as it was and keeps answering every later call.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"
#include "resource.h"

#define STATE_MAGIC 0x53534946u /* "SSIF" */
/* a communication point counts as the FMU's time within this fraction of it (or of 1 s):
 * hosts add up their steps, 1e-12 apart after 1e6 steps */
#define TIME_TOL 1e-9
#define HALF_STEP 0.5

typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    const char *name; /* given to the logger */
    char *own_name;   /* the instance's copy of it */
    fmi2Type type;
    fmi2Boolean logging_on;
    ModelPhase phase;
    fmi2Boolean continuous_time; /* ME: continuous-time mode (else event mode) */
    double time;
    double time_c; /* compensation of the summed steps (Kahan): time is t0 + sum h to an ulp */
    Model *model;
    double *stash; /* the model's state before a step, restored if the step fails */
    char msg[MODEL_MSG];
} Instance;

typedef struct {
    unsigned magic;
    unsigned size; /* doubles of model state */
    double time;
    double time_c; /* the compensation of the summed steps, so a replay is bit-exact */
    int phase;
    int continuous_time;
    double data[1];
} FmuState;

/* ------------------------------------------------------------------ logging */
/* The logger's message is a printf format (FMI 2.0): the text goes in with '%' doubled,
 * no arguments, so hosts that print it as it is (ctypes callbacks) see the text too. */
static void logf_(Instance *in, fmi2Status status, const char *fmt, ...)
{
    char buf[2 * MODEL_MSG], esc[4 * MODEL_MSG];
    size_t i, k = 0;
    va_list ap;
    if (!in || !in->logger) return;
    if (status == fmi2OK && !in->logging_on) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    res_decimal_points(buf); /* numbers as in the C locale, whatever the host's */
    for (i = 0; buf[i] && k + 2 < sizeof esc; i++) {
        if (buf[i] == '%') esc[k++] = '%';
        esc[k++] = buf[i];
    }
    esc[k] = '\0';
    in->logger(in->env, in->name, status, status == fmi2OK ? "logAll" : "logStatusError", esc);
}

static fmi2Status model_error(Instance *in, const char *fn)
{
    logf_(in, fmi2Error, "%s: %s", fn, in->msg);
    return fmi2Error;
}

static int check_phase(Instance *in, const char *fn, int allowed)
{
    /* allowed: bit mask of phases */
    if (!in) return 0;
    if (allowed & (1 << in->phase)) return 1;
    logf_(in, fmi2Error, "%s called %s", fn,
          in->phase == PHASE_INSTANTIATED ? "before initialization (call "
          "fmi2EnterInitializationMode and fmi2ExitInitializationMode first)" :
          in->phase == PHASE_INITIALIZATION ? "in initialization mode" :
          in->phase == PHASE_RUNNING ? "after initialization" : "after fmi2Terminate");
    return 0;
}

#define ANY ((1 << PHASE_INSTANTIATED) | (1 << PHASE_INITIALIZATION) | (1 << PHASE_RUNNING) | \
             (1 << PHASE_TERMINATED))
#define BEFORE_RUN ((1 << PHASE_INSTANTIATED) | (1 << PHASE_INITIALIZATION))
#define RUN (1 << PHASE_RUNNING)
#define INIT_OR_RUN ((1 << PHASE_INITIALIZATION) | (1 << PHASE_RUNNING))

/* ------------------------------------------------------------------ resource URI */
static int hexval(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* file:///p, file:/p, file://localhost/p (percent-decoded) -> /p; 0 on success */
static int uri_to_path(const char *uri, char *path, size_t size)
{
    const char *p;
    size_t k = 0;
    if (!uri || strncmp(uri, "file:", 5) != 0) return -1;
    p = uri + 5;
    if (strncmp(p, "//", 2) == 0) {
        p += 2;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
        else if (*p != '/') return -1; /* another host */
    }
    if (*p != '/') return -1;
#ifdef _WIN32
    if (p[1] && p[2] == ':') p++; /* /C:/... -> C:/... */
#endif
    for (; *p; p++) {
        char c = *p;
        if (c == '%') {
            int hi = hexval(p[1]), lo = hi < 0 ? -1 : hexval(p[2]);
            if (hi < 0 || lo < 0) return -1;
            c = (char)(hi * 16 + lo);
            p += 2;
        }
        if (k + 1 >= size) return -1;
        path[k++] = c;
    }
    while (k > 1 && path[k - 1] == '/') k--; /* no trailing slash */
    path[k] = '\0';
    return 0;
}

/* ------------------------------------------------------------------ common functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Instance *in = (Instance *)c;
    (void)nCategories; (void)categories;
    if (!in) return fmi2Error;
    in->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    Instance tmp, *in;
    char dir[4096];
    (void)visible;
    memset(&tmp, 0, sizeof tmp);
    if (!functions || !functions->logger) return NULL; /* FMI 2.0: the logger is required */
    tmp.logger = functions->logger;
    tmp.env = functions->componentEnvironment;
    tmp.name = instanceName ? instanceName : "";
    tmp.logging_on = loggingOn;
    if (!instanceName || !*instanceName) {
        logf_(&tmp, fmi2Error, "fmi2Instantiate: the instance name is empty");
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        logf_(&tmp, fmi2Error, "fmi2Instantiate: unknown FMU type %d", (int)fmuType);
        return NULL;
    }
    if (uri_to_path(fmuResourceLocation, dir, sizeof dir) != 0) {
        logf_(&tmp, fmi2Error, "fmi2Instantiate: the resource location '%s' is not a local "
              "file: URI", fmuResourceLocation ? fmuResourceLocation : "(null)");
        return NULL;
    }
    tmp.model = model_load(dir, tmp.msg);
    if (!tmp.model) {
        logf_(&tmp, fmi2Error, "fmi2Instantiate: %s", tmp.msg);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, model_guid(tmp.model)) != 0) {
        logf_(&tmp, fmi2Error, "fmi2Instantiate: GUID '%s' does not match the FMU's '%s' "
              "(modelDescription.xml and resources of different builds?)",
              fmuGUID ? fmuGUID : "(null)", model_guid(tmp.model));
        model_free(tmp.model);
        return NULL;
    }
    in = (Instance *)calloc(1, sizeof(Instance));
    if (in) in->own_name = (char *)malloc(strlen(instanceName) + 1);
    if (in) in->stash = (double *)malloc((model_state_size(tmp.model) + 1) * sizeof(double));
    if (!in || !in->own_name || !in->stash) {
        logf_(&tmp, fmi2Error, "fmi2Instantiate: out of memory");
        if (in) {
            free(in->own_name);
            free(in);
        }
        model_free(tmp.model);
        return NULL;
    }
    strcpy(in->own_name, instanceName);
    in->name = in->own_name;
    in->logger = tmp.logger;
    in->env = tmp.env;
    in->type = fmuType;
    in->logging_on = loggingOn;
    in->phase = PHASE_INSTANTIATED;
    in->model = tmp.model;
    if (model_info(in->model)) logf_(in, fmi2OK, "fmi2Instantiate: %s", model_info(in->model));
    return in;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!in) return;
    model_free(in->model);
    free(in->stash);
    free(in->own_name);
    free(in);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    Instance *in = (Instance *)c;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!check_phase(in, "fmi2SetupExperiment", 1 << PHASE_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime)) {
        logf_(in, fmi2Error, "fmi2SetupExperiment: start time %g is not finite", startTime);
        return fmi2Error;
    }
    in->time = startTime;
    in->time_c = 0.0;
    model_set_time(in->model, startTime);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!check_phase(in, "fmi2EnterInitializationMode", 1 << PHASE_INSTANTIATED))
        return fmi2Error;
    in->phase = PHASE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!check_phase(in, "fmi2ExitInitializationMode", 1 << PHASE_INITIALIZATION))
        return fmi2Error;
    if (model_exit_initialization(in->model, in->msg))
        return model_error(in, "fmi2ExitInitializationMode");
    in->phase = PHASE_RUNNING;
    in->continuous_time = fmi2False; /* ME: event mode */
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!check_phase(in, "fmi2Terminate", INIT_OR_RUN)) return fmi2Error;
    in->phase = PHASE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!in) return fmi2Error;
    model_reset(in->model);
    in->time = 0.0;
    in->time_c = 0.0;
    model_set_time(in->model, 0.0);
    in->phase = PHASE_INSTANTIATED;
    return fmi2OK;
}

/* ------------------------------------------------------------------ variables */
static int check_vrs(Instance *in, const char *fn, const fmi2ValueReference vr[], size_t nvr,
                     const void *values)
{
    size_t i;
    const unsigned nv = model_num_variables(in->model);
    if (nvr && (!vr || !values)) {
        logf_(in, fmi2Error, "%s: null array argument", fn);
        return 0;
    }
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= nv) {
            logf_(in, fmi2Error, "%s: value reference %u out of range (0 to %u)", fn,
                  (unsigned)vr[i], nv - 1);
            return 0;
        }
    }
    return 1;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    if (!in || !check_vrs(in, "fmi2GetReal", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (model_get_real(in->model, vr[i], &value[i], in->msg)) return model_error(in, "fmi2GetReal");
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    fmi2Status status = fmi2OK;
    if (!in || !check_vrs(in, "fmi2SetReal", vr, nvr, value)) return fmi2Error;
    if (!check_phase(in, "fmi2SetReal", ANY & ~(1 << PHASE_TERMINATED))) return fmi2Error;
    for (i = 0; i < nvr; i++) /* every valid value is set; each refusal is logged */
        if (model_set_real(in->model, vr[i], value[i], in->phase, in->msg))
            status = model_error(in, "fmi2SetReal");
    return status;
}

static fmi2Status no_variables(Instance *in, const char *fn, size_t nvr)
{
    if (!in) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    logf_(in, fmi2Error, "%s: this FMU has no variables of that type", fn);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    if (!in || !check_vrs(in, "fmi2GetInteger", vr, nvr, value)) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        int v = 0;
        if (model_get_integer(in->model, vr[i], &v, in->msg)) return model_error(in, "fmi2GetInteger");
        value[i] = v;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    fmi2Status status = fmi2OK;
    if (!in || !check_vrs(in, "fmi2SetInteger", vr, nvr, value)) return fmi2Error;
    if (!check_phase(in, "fmi2SetInteger", ANY & ~(1 << PHASE_TERMINATED))) return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (model_set_integer(in->model, vr[i], value[i], in->phase, in->msg))
            status = model_error(in, "fmi2SetInteger");
    return status;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    (void)vr; (void)value;
    return no_variables((Instance *)c, "fmi2GetBoolean", nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)vr; (void)value;
    return no_variables((Instance *)c, "fmi2GetString", nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    (void)vr; (void)value;
    return no_variables((Instance *)c, "fmi2SetBoolean", nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)vr; (void)value;
    return no_variables((Instance *)c, "fmi2SetString", nvr);
}

/* ------------------------------------------------------------------ FMU state */
static FmuState *new_state(Instance *in)
{
    const size_t size = model_state_size(in->model);
    FmuState *s = (FmuState *)calloc(1, sizeof(FmuState) + size * sizeof(double));
    if (s) {
        s->magic = STATE_MAGIC;
        s->size = (unsigned)size;
    }
    return s;
}

static void save_state(Instance *in, FmuState *s)
{
    s->time = in->time;
    s->time_c = in->time_c;
    s->phase = (int)in->phase;
    s->continuous_time = in->continuous_time;
    model_state_save(in->model, s->data);
}

static int state_fits(Instance *in, const FmuState *s)
{
    return s && s->magic == STATE_MAGIC && s->size == model_state_size(in->model) &&
           s->phase >= PHASE_INSTANTIATED && s->phase <= PHASE_TERMINATED;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *in = (Instance *)c;
    FmuState *s;
    if (!in) return fmi2Error;
    if (!FMUstate) {
        logf_(in, fmi2Error, "fmi2GetFMUstate: null pointer");
        return fmi2Error;
    }
    s = (FmuState *)*FMUstate;
    if (!state_fits(in, s)) { /* a new state (a foreign pointer is not ours to free) */
        s = new_state(in);
        if (!s) {
            logf_(in, fmi2Error, "fmi2GetFMUstate: out of memory");
            return fmi2Error;
        }
    }
    save_state(in, s);
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    Instance *in = (Instance *)c;
    const FmuState *s = (const FmuState *)FMUstate;
    if (!in) return fmi2Error;
    if (!state_fits(in, s)) {
        logf_(in, fmi2Error, "fmi2SetFMUstate: not a state of this FMU");
        return fmi2Error;
    }
    if (model_state_restore(in->model, s->data, in->msg)) return model_error(in, "fmi2SetFMUstate");
    in->time = s->time;
    in->time_c = s->time_c;
    model_set_time(in->model, s->time);
    in->phase = (ModelPhase)s->phase;
    in->continuous_time = s->continuous_time;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    if (!c) return fmi2Error;
    if (FMUstate && *FMUstate) {
        free(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    Instance *in = (Instance *)c;
    if (!in) return fmi2Error;
    if (!state_fits(in, (const FmuState *)FMUstate) || !size) {
        logf_(in, fmi2Error, "fmi2SerializedFMUstateSize: not a state of this FMU");
        return fmi2Error;
    }
    *size = sizeof(FmuState) + model_state_size(in->model) * sizeof(double);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte bytes[],
                                 size_t size)
{
    Instance *in = (Instance *)c;
    const size_t need = in ? sizeof(FmuState) + model_state_size(in->model) * sizeof(double) : 0;
    if (!in) return fmi2Error;
    if (!state_fits(in, (const FmuState *)FMUstate) || !bytes || size < need) {
        logf_(in, fmi2Error, "fmi2SerializeFMUstate: not a state of this FMU, or %lu bytes "
              "given for %lu", (unsigned long)size, (unsigned long)need);
        return fmi2Error;
    }
    memcpy(bytes, FMUstate, need);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    Instance *in = (Instance *)c;
    const size_t need = in ? sizeof(FmuState) + model_state_size(in->model) * sizeof(double) : 0;
    FmuState *s;
    if (!in) return fmi2Error;
    if (!bytes || !FMUstate || size != need) {
        logf_(in, fmi2Error, "fmi2DeSerializeFMUstate: %lu bytes, a state of this FMU has %lu",
              (unsigned long)size, (unsigned long)need);
        return fmi2Error;
    }
    s = (FmuState *)malloc(need);
    if (!s) {
        logf_(in, fmi2Error, "fmi2DeSerializeFMUstate: out of memory");
        return fmi2Error;
    }
    memcpy(s, bytes, need);
    if (!state_fits(in, s)) {
        free(s);
        logf_(in, fmi2Error, "fmi2DeSerializeFMUstate: the bytes are not a state of this FMU");
        return fmi2Error;
    }
    *FMUstate = s;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    Instance *in = (Instance *)c;
    if (!in) return fmi2Error;
    if ((nUnknown && (!vUnknown_ref || !dvUnknown)) || (nKnown && (!vKnown_ref || !dvKnown))) {
        logf_(in, fmi2Error, "fmi2GetDirectionalDerivative: null array argument");
        return fmi2Error;
    }
    if (!check_phase(in, "fmi2GetDirectionalDerivative", INIT_OR_RUN)) return fmi2Error;
    if (!check_vrs(in, "fmi2GetDirectionalDerivative", vUnknown_ref, nUnknown, dvUnknown) ||
        !check_vrs(in, "fmi2GetDirectionalDerivative", vKnown_ref, nKnown, dvKnown))
        return fmi2Error;
    if (model_directional_derivative(in->model, vUnknown_ref, nUnknown, vKnown_ref, nKnown,
                                     dvKnown, dvUnknown, in->msg))
        return model_error(in, "fmi2GetDirectionalDerivative");
    return fmi2OK;
}

/* ------------------------------------------------------------------ co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    fmi2Status status = fmi2OK;
    if (!in || !check_vrs(in, "fmi2SetRealInputDerivatives", vr, nvr, value)) return fmi2Error;
    if (nvr && !order) return fmi2Error;
    if (!check_phase(in, "fmi2SetRealInputDerivatives", ANY & ~(1 << PHASE_TERMINATED)))
        return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (model_set_input_derivative(in->model, vr[i], order[i], value[i], in->msg))
            status = model_error(in, "fmi2SetRealInputDerivatives");
    return status;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    Instance *in = (Instance *)c;
    (void)vr; (void)order; (void)value;
    if (!in) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    logf_(in, fmi2Error, "fmi2GetRealOutputDerivatives: no output derivatives "
          "(maxOutputDerivativeOrder = 0)");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *in = (Instance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!in) return fmi2Error;
    if (in->type != fmi2CoSimulation) {
        logf_(in, fmi2Error, "fmi2DoStep: the instance was created for model exchange");
        return fmi2Error;
    }
    if (!check_phase(in, "fmi2DoStep", RUN)) return fmi2Error;
    if (!(isfinite(communicationStepSize) && communicationStepSize > 0.0) ||
        !isfinite(currentCommunicationPoint)) {
        logf_(in, fmi2Error, "fmi2DoStep: communication step %g s must be positive (at t = %g s)",
              communicationStepSize, currentCommunicationPoint);
        return fmi2Error;
    }
    /* the host's communication point names the FMU's own time to the nearest half step:
     * a host that sums its steps (t += h, as fmpy does) drifts from the compensated sum by
     * up to 1e-2 h over 1e7 steps; a jump by a step or more, or back, is misuse */
    if (!(fabs(currentCommunicationPoint - in->time) <=
          TIME_TOL * (fabs(in->time) > 1.0 ? fabs(in->time) : 1.0) +
              HALF_STEP * communicationStepSize)) {
        logf_(in, fmi2Error, "fmi2DoStep: the communication point %.17g s is not the FMU's "
              "time %.17g s (a step starts where the last one ended; use fmi2SetFMUstate to "
              "go back)", currentCommunicationPoint, in->time);
        return fmi2Error;
    }
    model_state_save(in->model, in->stash);
    if (model_do_step(in->model, in->time, communicationStepSize, in->msg)) {
        char keep[MODEL_MSG];
        memcpy(keep, in->msg, MODEL_MSG);
        if (model_state_restore(in->model, in->stash, in->msg) == 0) memcpy(in->msg, keep, MODEL_MSG);
        model_set_time(in->model, in->time);
        return model_error(in, "fmi2DoStep");
    }
    {
        const double y = communicationStepSize - in->time_c, t = in->time + y;
        in->time_c = (t - in->time) - y;
        in->time = t;
    }
    model_set_time(in->model, in->time);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    Instance *in = (Instance *)c;
    logf_(in, fmi2Error, "fmi2CancelStep: steps are never asynchronous here");
    return fmi2Error;
}

static fmi2Status no_status(Instance *in, const char *fn)
{
    logf_(in, fmi2Error, "%s: no asynchronous step is pending", fn);
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    return no_status((Instance *)c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *in = (Instance *)c;
    if (in && s == fmi2LastSuccessfulTime && value) {
        *value = in->time;
        return fmi2OK;
    }
    return no_status(in, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    return no_status((Instance *)c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *in = (Instance *)c;
    if (in && s == fmi2Terminated && value) {
        *value = fmi2False;
        return fmi2OK;
    }
    return no_status(in, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    return no_status((Instance *)c, "fmi2GetStringStatus");
}

/* ------------------------------------------------------------------ model exchange */
static int me_only(Instance *in, const char *fn)
{
    if (!in) return 0;
    if (in->type == fmi2ModelExchange) return 1;
    logf_(in, fmi2Error, "%s: the instance was created for co-simulation", fn);
    return 0;
}

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!me_only(in, "fmi2EnterEventMode") || !check_phase(in, "fmi2EnterEventMode", RUN))
        return fmi2Error;
    in->continuous_time = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    Instance *in = (Instance *)c;
    if (!me_only(in, "fmi2NewDiscreteStates") || !check_phase(in, "fmi2NewDiscreteStates", RUN))
        return fmi2Error;
    if (!info) return fmi2Error;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = model_next_event(in->model, in->time, &info->nextEventTime)
                                 ? fmi2True : fmi2False;
    if (!info->nextEventTimeDefined) info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!me_only(in, "fmi2EnterContinuousTimeMode") ||
        !check_phase(in, "fmi2EnterContinuousTimeMode", RUN))
        return fmi2Error;
    in->continuous_time = fmi2True;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    Instance *in = (Instance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!me_only(in, "fmi2CompletedIntegratorStep") ||
        !check_phase(in, "fmi2CompletedIntegratorStep", RUN) || !enterEventMode ||
        !terminateSimulation)
        return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    Instance *in = (Instance *)c;
    if (!me_only(in, "fmi2SetTime")) return fmi2Error;
    if (!isfinite(time)) {
        logf_(in, fmi2Error, "fmi2SetTime: time %g is not finite", time);
        return fmi2Error;
    }
    in->time = time;
    in->time_c = 0.0;
    model_set_time(in->model, time);
    return fmi2OK;
}

static int check_states(Instance *in, const char *fn, const void *x, size_t nx)
{
    if (!me_only(in, fn)) return 0;
    if (nx != model_num_states(in->model) || (nx && !x)) {
        logf_(in, fmi2Error, "%s: %lu states given, the FMU has %lu", fn, (unsigned long)nx,
              (unsigned long)model_num_states(in->model));
        return 0;
    }
    return 1;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    Instance *in = (Instance *)c;
    if (!check_states(in, "fmi2SetContinuousStates", x, nx)) return fmi2Error;
    if (model_set_states(in->model, x, in->msg)) return model_error(in, "fmi2SetContinuousStates");
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    Instance *in = (Instance *)c;
    if (!check_states(in, "fmi2GetDerivatives", derivatives, nx)) return fmi2Error;
    model_get_derivatives(in->model, derivatives);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    Instance *in = (Instance *)c;
    (void)eventIndicators;
    if (!me_only(in, "fmi2GetEventIndicators")) return fmi2Error;
    if (ni != 0) {
        logf_(in, fmi2Error, "fmi2GetEventIndicators: %lu indicators asked, the FMU has none",
              (unsigned long)ni);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    Instance *in = (Instance *)c;
    if (!check_states(in, "fmi2GetContinuousStates", x, nx)) return fmi2Error;
    model_get_states(in->model, x);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    Instance *in = (Instance *)c;
    if (!check_states(in, "fmi2GetNominalsOfContinuousStates", x_nominal, nx)) return fmi2Error;
    model_get_nominals(in->model, x_nominal);
    return fmi2OK;
}
