/* FMI 2.0 core of the native FMUs: every fmi2 function, for Model Exchange and
 * Co-Simulation, over the model interface of model.h (one model per binary).
 *
 * The core owns the instance: the callbacks and the instance name, the life-cycle phase,
 * the time, the resource location (file: URIs of every form FMI 2.0 allows, with percent
 * encoding) and the GUID check against the one in the resources.
 *
 * The state machine is the standard's (FMI 2.0.4, sections 3.2.3 and 4.2.4): CALLS below
 * gives, per fmi2 function, the states of a Model Exchange and of a Co-Simulation
 * instance in which it may be called, and every function consults it first.  Misuse (a
 * call in a state that does not allow it, a Model Exchange call on a Co-Simulation
 * instance or the reverse, a value reference out of range, a non-positive step, a
 * non-finite value, a wrong GUID) is logged with status error, naming the function and
 * the state, and answered with fmi2Error.  Where the standard then puts the instance in
 * its Error state (only fmi2Reset and fmi2FreeInstance are sure to work), these FMUs stay
 * in the state they were in: a refused call changes nothing, a refused step is rolled
 * back, and the instance keeps answering every call its state allows.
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
    unsigned state; /* one of the ST_ bits */
    int stale; /* the last step was refused: outputs refused until a step succeeds */
    char refusal[MODEL_MSG]; /* why */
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
    unsigned state; /* the instance's ST_ state */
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

/* ------------------------------------------------------------------ state machine */
/* The states of FMI 2.0.4 these FMUs reach, one bit each.  Model Exchange: Instantiated,
 * Initialization Mode, Event Mode, Continuous-Time Mode, Terminated; Co-Simulation:
 * Instantiated, Initialization Mode, Step Complete, Terminated.  Steps are synchronous
 * (no Step In Progress or Step Canceled) and a refused step is rolled back (no Step
 * Failed); no call puts an instance in the Error state (see the top of this file). */
#define ST_INSTANTIATED 0x01u
#define ST_INITIALIZATION 0x02u
#define ST_EVENT 0x04u         /* Model Exchange: Event Mode */
#define ST_CONTINUOUS 0x08u    /* Model Exchange: Continuous-Time Mode */
#define ST_STEP_COMPLETE 0x10u /* Co-Simulation: initialized, Step Complete */
#define ST_TERMINATED 0x20u
#define ST_ALL_ME (ST_INSTANTIATED | ST_INITIALIZATION | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED)
#define ST_ALL_CS (ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE | ST_TERMINATED)
#define ST_INIT_ON_ME (ST_INITIALIZATION | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED)
#define ST_INIT_ON_CS (ST_INITIALIZATION | ST_STEP_COMPLETE | ST_TERMINATED)

typedef enum {
    F_SetDebugLogging, F_SetupExperiment, F_EnterInitializationMode,
    F_ExitInitializationMode, F_Terminate, F_Reset,
    F_GetReal, F_GetInteger, F_GetBoolean, F_GetString,
    F_SetReal, F_SetInteger, F_SetBoolean, F_SetString,
    F_GetFMUstate, F_SetFMUstate, F_FreeFMUstate,
    F_SerializedFMUstateSize, F_SerializeFMUstate, F_DeSerializeFMUstate,
    F_GetDirectionalDerivative,
    F_EnterEventMode, F_NewDiscreteStates, F_EnterContinuousTimeMode,
    F_CompletedIntegratorStep, F_SetTime, F_SetContinuousStates, F_GetDerivatives,
    F_GetEventIndicators, F_GetContinuousStates, F_GetNominalsOfContinuousStates,
    F_SetRealInputDerivatives, F_GetRealOutputDerivatives, F_DoStep, F_CancelStep,
    F_GetStatus, F_GetRealStatus, F_GetIntegerStatus, F_GetBooleanStatus,
    F_GetStringStatus,
    F_COUNT
} Function;

/* Per function: its name and the states in which a Model Exchange (me) and a
 * Co-Simulation (cs) instance take it (0: not a function of that interface), from the
 * standard's tables (FMI 2.0.4, 3.2.3 and 4.2.4) restricted to the states above.
 * fmi2GetTypesPlatform, fmi2GetVersion, fmi2Instantiate and fmi2FreeInstance take no
 * state (fmi2FreeInstance is allowed in every state an instance can be in). */
static const struct {
    const char *name;
    unsigned me, cs;
} CALLS[F_COUNT] = {
    [F_SetDebugLogging] = {"fmi2SetDebugLogging", ST_ALL_ME, ST_ALL_CS},
    [F_SetupExperiment] = {"fmi2SetupExperiment", ST_INSTANTIATED, ST_INSTANTIATED},
    [F_EnterInitializationMode] = {"fmi2EnterInitializationMode", ST_INSTANTIATED,
                                   ST_INSTANTIATED},
    [F_ExitInitializationMode] = {"fmi2ExitInitializationMode", ST_INITIALIZATION,
                                  ST_INITIALIZATION},
    [F_Terminate] = {"fmi2Terminate", ST_EVENT | ST_CONTINUOUS, ST_STEP_COMPLETE},
    [F_Reset] = {"fmi2Reset", ST_ALL_ME, ST_ALL_CS},
    [F_GetReal] = {"fmi2GetReal", ST_INIT_ON_ME, ST_INIT_ON_CS},
    [F_GetInteger] = {"fmi2GetInteger", ST_INIT_ON_ME, ST_INIT_ON_CS},
    [F_GetBoolean] = {"fmi2GetBoolean", ST_INIT_ON_ME, ST_INIT_ON_CS},
    [F_GetString] = {"fmi2GetString", ST_INIT_ON_ME, ST_INIT_ON_CS},
    [F_SetReal] = {"fmi2SetReal", ST_INSTANTIATED | ST_INITIALIZATION | ST_EVENT | ST_CONTINUOUS,
                   ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE},
    [F_SetInteger] = {"fmi2SetInteger", ST_INSTANTIATED | ST_INITIALIZATION | ST_EVENT,
                      ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE},
    [F_SetBoolean] = {"fmi2SetBoolean", ST_INSTANTIATED | ST_INITIALIZATION | ST_EVENT,
                      ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE},
    [F_SetString] = {"fmi2SetString", ST_INSTANTIATED | ST_INITIALIZATION | ST_EVENT,
                     ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE},
    [F_GetFMUstate] = {"fmi2GetFMUstate", ST_ALL_ME, ST_ALL_CS},
    [F_SetFMUstate] = {"fmi2SetFMUstate", ST_ALL_ME, ST_ALL_CS},
    [F_FreeFMUstate] = {"fmi2FreeFMUstate", ST_ALL_ME, ST_ALL_CS},
    [F_SerializedFMUstateSize] = {"fmi2SerializedFMUstateSize", ST_ALL_ME, ST_ALL_CS},
    [F_SerializeFMUstate] = {"fmi2SerializeFMUstate", ST_ALL_ME, ST_ALL_CS},
    [F_DeSerializeFMUstate] = {"fmi2DeSerializeFMUstate", ST_ALL_ME, ST_ALL_CS},
    [F_GetDirectionalDerivative] = {"fmi2GetDirectionalDerivative", ST_INIT_ON_ME,
                                    ST_INIT_ON_CS},
    [F_EnterEventMode] = {"fmi2EnterEventMode", ST_EVENT | ST_CONTINUOUS, 0},
    [F_NewDiscreteStates] = {"fmi2NewDiscreteStates", ST_EVENT, 0},
    [F_EnterContinuousTimeMode] = {"fmi2EnterContinuousTimeMode", ST_EVENT, 0},
    [F_CompletedIntegratorStep] = {"fmi2CompletedIntegratorStep", ST_CONTINUOUS, 0},
    [F_SetTime] = {"fmi2SetTime", ST_EVENT | ST_CONTINUOUS, 0},
    [F_SetContinuousStates] = {"fmi2SetContinuousStates", ST_CONTINUOUS, 0},
    [F_GetDerivatives] = {"fmi2GetDerivatives", ST_EVENT | ST_CONTINUOUS | ST_TERMINATED, 0},
    [F_GetEventIndicators] = {"fmi2GetEventIndicators", ST_INIT_ON_ME, 0},
    [F_GetContinuousStates] = {"fmi2GetContinuousStates", ST_INIT_ON_ME, 0},
    [F_GetNominalsOfContinuousStates] = {"fmi2GetNominalsOfContinuousStates",
                                         ST_INSTANTIATED | ST_EVENT | ST_CONTINUOUS |
                                             ST_TERMINATED, 0},
    [F_SetRealInputDerivatives] = {"fmi2SetRealInputDerivatives", 0,
                                   ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP_COMPLETE},
    [F_GetRealOutputDerivatives] = {"fmi2GetRealOutputDerivatives", 0,
                                    ST_STEP_COMPLETE | ST_TERMINATED},
    [F_DoStep] = {"fmi2DoStep", 0, ST_STEP_COMPLETE},
    [F_CancelStep] = {"fmi2CancelStep", 0, 0}, /* only in Step In Progress: never here */
    [F_GetStatus] = {"fmi2GetStatus", 0, ST_STEP_COMPLETE | ST_TERMINATED},
    [F_GetRealStatus] = {"fmi2GetRealStatus", 0, ST_STEP_COMPLETE | ST_TERMINATED},
    [F_GetIntegerStatus] = {"fmi2GetIntegerStatus", 0, ST_STEP_COMPLETE | ST_TERMINATED},
    [F_GetBooleanStatus] = {"fmi2GetBooleanStatus", 0, ST_STEP_COMPLETE | ST_TERMINATED},
    [F_GetStringStatus] = {"fmi2GetStringStatus", 0, ST_STEP_COMPLETE | ST_TERMINATED},
};

static const char *state_name(unsigned st)
{
    switch (st) {
    case ST_INSTANTIATED: return "Instantiated";
    case ST_INITIALIZATION: return "Initialization Mode";
    case ST_EVENT: return "Event Mode";
    case ST_CONTINUOUS: return "Continuous-Time Mode";
    case ST_STEP_COMPLETE: return "Step Complete";
    case ST_TERMINATED: return "Terminated";
    default: return "an unknown state";
    }
}

static const char *state_hint(unsigned st)
{
    switch (st) {
    case ST_INSTANTIATED: return "before initialization (call fmi2EnterInitializationMode "
                                 "and fmi2ExitInitializationMode first)";
    case ST_INITIALIZATION: return "in initialization mode";
    case ST_TERMINATED: return "after fmi2Terminate (fmi2Reset starts again)";
    default: return "after initialization";
    }
}

/* The model's phase of a core state (what a variable may be set in). */
static ModelPhase model_phase(const Instance *in)
{
    switch (in->state) {
    case ST_INSTANTIATED: return PHASE_INSTANTIATED;
    case ST_INITIALIZATION: return PHASE_INITIALIZATION;
    case ST_TERMINATED: return PHASE_TERMINATED;
    default: return PHASE_RUNNING;
    }
}

/* 1 if the instance takes function f in its state; else 0, with the refusal logged. */
static int allowed(Instance *in, Function f)
{
    const int me = in->type == fmi2ModelExchange;
    const unsigned mask = me ? CALLS[f].me : CALLS[f].cs;
    char states[160] = "";
    unsigned bit;
    if (mask & in->state) return 1;
    if (!CALLS[f].me && !CALLS[f].cs) {
        logf_(in, fmi2Error, "%s: no asynchronous step is ever pending (the steps are "
              "synchronous)", CALLS[f].name);
        return 0;
    }
    if (!mask) {
        logf_(in, fmi2Error, "%s is a %s function; the instance was created for %s",
              CALLS[f].name, me ? "Co-Simulation" : "Model Exchange",
              me ? "model exchange" : "co-simulation");
        return 0;
    }
    for (bit = 1u; bit <= ST_TERMINATED; bit <<= 1)
        if (mask & bit) {
            if (states[0]) strcat(states, ", ");
            strcat(states, state_name(bit));
        }
    logf_(in, fmi2Error, "%s called %s: the instance is in %s, the function is allowed in %s "
          "(FMI 2.0 %s state machine)", CALLS[f].name, state_hint(in->state),
          state_name(in->state), states, me ? "Model Exchange" : "Co-Simulation");
    return 0;
}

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
    if (!in || !allowed(in, F_SetDebugLogging)) return fmi2Error;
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
    in->state = ST_INSTANTIATED;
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
    if (!in || !allowed(in, F_SetupExperiment)) return fmi2Error;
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
    if (!in || !allowed(in, F_EnterInitializationMode)) return fmi2Error;
    in->state = ST_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!in || !allowed(in, F_ExitInitializationMode)) return fmi2Error;
    if (model_exit_initialization(in->model, in->msg))
        return model_error(in, "fmi2ExitInitializationMode");
    in->state = in->type == fmi2ModelExchange ? ST_EVENT : ST_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!in || !allowed(in, F_Terminate)) return fmi2Error;
    in->state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!in || !allowed(in, F_Reset)) return fmi2Error;
    model_reset(in->model);
    in->time = 0.0;
    in->time_c = 0.0;
    model_set_time(in->model, 0.0);
    in->state = ST_INSTANTIATED;
    in->stale = 0;
    return fmi2OK;
}

/* ------------------------------------------------------------------ variables */
/* 1 unless the last step was refused (then the refusal is logged): after a refused step
 * the outputs are refused until a step succeeds or the state is set or reset */
static int fresh(Instance *in, const char *fn)
{
    if (!in->stale) return 1;
    logf_(in, fmi2Error, "%s: the last fmi2DoStep was refused (%s), so the values would "
          "describe a state the FMU did not reach: remove the cause and step again, or go "
          "back with fmi2SetFMUstate or fmi2Reset", fn, in->refusal);
    return 0;
}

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
    if (!in || !allowed(in, F_GetReal) || !fresh(in, "fmi2GetReal") ||
        !check_vrs(in, "fmi2GetReal", vr, nvr, value))
        return fmi2Error;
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
    if (!in || !allowed(in, F_SetReal) || !check_vrs(in, "fmi2SetReal", vr, nvr, value))
        return fmi2Error;
    for (i = 0; i < nvr; i++) /* every valid value is set; each refusal is logged */
        if (model_set_real(in->model, vr[i], value[i], model_phase(in), in->msg))
            status = model_error(in, "fmi2SetReal");
    return status;
}

static fmi2Status no_variables(Instance *in, Function f, size_t nvr)
{
    if (!in || !allowed(in, f)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    logf_(in, fmi2Error, "%s: this FMU has no variables of that type", CALLS[f].name);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    Instance *in = (Instance *)c;
    size_t i;
    if (!in || !allowed(in, F_GetInteger) || !fresh(in, "fmi2GetInteger") ||
        !check_vrs(in, "fmi2GetInteger", vr, nvr, value))
        return fmi2Error;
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
    if (!in || !allowed(in, F_SetInteger) ||
        !check_vrs(in, "fmi2SetInteger", vr, nvr, value))
        return fmi2Error;
    for (i = 0; i < nvr; i++)
        if (model_set_integer(in->model, vr[i], value[i], model_phase(in), in->msg))
            status = model_error(in, "fmi2SetInteger");
    return status;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    (void)vr; (void)value;
    return no_variables((Instance *)c, F_GetBoolean, nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    (void)vr; (void)value;
    return no_variables((Instance *)c, F_GetString, nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    (void)vr; (void)value;
    return no_variables((Instance *)c, F_SetBoolean, nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    (void)vr; (void)value;
    return no_variables((Instance *)c, F_SetString, nvr);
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
    s->state = in->state;
    model_state_save(in->model, s->data);
}

static int state_fits(Instance *in, const FmuState *s)
{
    /* one state, and one an instance of this interface can be in */
    const unsigned states = in->type == fmi2ModelExchange ? ST_ALL_ME : ST_ALL_CS;
    return s && s->magic == STATE_MAGIC && s->size == model_state_size(in->model) &&
           (s->state & states) && !(s->state & (s->state - 1u));
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *in = (Instance *)c;
    FmuState *s;
    if (!in || !allowed(in, F_GetFMUstate)) return fmi2Error;
    if (!FMUstate) {
        logf_(in, fmi2Error, "fmi2GetFMUstate: null pointer");
        return fmi2Error;
    }
    s = (FmuState *)*FMUstate;
    /* a block of ours of this size is overwritten (whichever instance or mode made it);
     * else a new one (a foreign pointer is not ours to free) */
    if (!(s && s->magic == STATE_MAGIC && s->size == model_state_size(in->model))) {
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
    if (!in || !allowed(in, F_SetFMUstate)) return fmi2Error;
    if (!state_fits(in, s)) {
        logf_(in, fmi2Error, "fmi2SetFMUstate: not a state of this FMU (or one of an "
              "instance of the other interface in a state this one cannot be in)");
        return fmi2Error;
    }
    if (model_state_restore(in->model, s->data, in->msg)) return model_error(in, "fmi2SetFMUstate");
    in->time = s->time;
    in->time_c = s->time_c;
    model_set_time(in->model, s->time);
    in->state = s->state;
    in->stale = 0;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    Instance *in = (Instance *)c;
    if (!in || !allowed(in, F_FreeFMUstate)) return fmi2Error;
    if (FMUstate && *FMUstate) {
        free(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    Instance *in = (Instance *)c;
    if (!in || !allowed(in, F_SerializedFMUstateSize)) return fmi2Error;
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
    if (!in || !allowed(in, F_SerializeFMUstate)) return fmi2Error;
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
    if (!in || !allowed(in, F_DeSerializeFMUstate)) return fmi2Error;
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
    if (!in || !allowed(in, F_GetDirectionalDerivative)) return fmi2Error;
    if ((nUnknown && (!vUnknown_ref || !dvUnknown)) || (nKnown && (!vKnown_ref || !dvKnown))) {
        logf_(in, fmi2Error, "fmi2GetDirectionalDerivative: null array argument");
        return fmi2Error;
    }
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
    if (!in || !allowed(in, F_SetRealInputDerivatives) ||
        !check_vrs(in, "fmi2SetRealInputDerivatives", vr, nvr, value))
        return fmi2Error;
    if (nvr && !order) {
        logf_(in, fmi2Error, "fmi2SetRealInputDerivatives: null array argument");
        return fmi2Error;
    }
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
    if (!in || !allowed(in, F_GetRealOutputDerivatives)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    logf_(in, fmi2Error, "fmi2GetRealOutputDerivatives: no output derivatives "
          "(maxOutputDerivativeOrder = 0)");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Instance *in = (Instance *)c;
    int step;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!in || !allowed(in, F_DoStep)) return fmi2Error;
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
    in->msg[0] = '\0';
    step = model_do_step(in->model, in->time, communicationStepSize, in->msg);
    if (step < 0) {
        char keep[MODEL_MSG];
        memcpy(keep, in->msg, MODEL_MSG);
        if (model_state_restore(in->model, in->stash, in->msg) == 0) memcpy(in->msg, keep, MODEL_MSG);
        model_set_time(in->model, in->time);
        /* the outputs would now follow new inputs on a state the FMU did not advance: a
         * host that ignores the error must not read plausible numbers */
        in->stale = 1;
        memcpy(in->refusal, keep, MODEL_MSG);
        return model_error(in, "fmi2DoStep");
    }
    if (step > 0) logf_(in, fmi2Warning, "fmi2DoStep: %s", in->msg); /* taken, with a warning */
    in->stale = 0;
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
    if (in) allowed(in, F_CancelStep); /* never allowed: logs why */
    return fmi2Error;
}

static fmi2Status no_status(Instance *in, Function f)
{
    if (!in || !allowed(in, f)) return fmi2Error;
    logf_(in, fmi2Error, "%s: no asynchronous step is pending (that status is not defined)",
          CALLS[f].name);
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s; (void)value;
    return no_status((Instance *)c, F_GetStatus);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *in = (Instance *)c;
    if (in && s == fmi2LastSuccessfulTime && value && allowed(in, F_GetRealStatus)) {
        *value = in->time;
        return fmi2OK;
    }
    return no_status(in, F_GetRealStatus);
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s; (void)value;
    return no_status((Instance *)c, F_GetIntegerStatus);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *in = (Instance *)c;
    if (in && s == fmi2Terminated && value && allowed(in, F_GetBooleanStatus)) {
        *value = fmi2False;
        return fmi2OK;
    }
    return no_status(in, F_GetBooleanStatus);
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s; (void)value;
    return no_status((Instance *)c, F_GetStringStatus);
}

/* ------------------------------------------------------------------ model exchange */
fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (!in || !allowed(in, F_EnterEventMode)) return fmi2Error;
    in->state = ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    Instance *in = (Instance *)c;
    if (!in || !allowed(in, F_NewDiscreteStates)) return fmi2Error;
    if (!info) {
        logf_(in, fmi2Error, "fmi2NewDiscreteStates: null pointer");
        return fmi2Error;
    }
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
    if (!in || !allowed(in, F_EnterContinuousTimeMode)) return fmi2Error;
    in->state = ST_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    Instance *in = (Instance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!in || !allowed(in, F_CompletedIntegratorStep)) return fmi2Error;
    if (!enterEventMode || !terminateSimulation) {
        logf_(in, fmi2Error, "fmi2CompletedIntegratorStep: null pointer");
        return fmi2Error;
    }
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    Instance *in = (Instance *)c;
    if (!in || !allowed(in, F_SetTime)) return fmi2Error;
    if (!isfinite(time)) {
        logf_(in, fmi2Error, "fmi2SetTime: time %g is not finite", time);
        return fmi2Error;
    }
    in->time = time;
    in->time_c = 0.0;
    model_set_time(in->model, time);
    return fmi2OK;
}

static int check_states(Instance *in, Function f, const void *x, size_t nx)
{
    if (!in || !allowed(in, f)) return 0;
    if (nx != model_num_states(in->model) || (nx && !x)) {
        logf_(in, fmi2Error, "%s: %lu states given, the FMU has %lu", CALLS[f].name,
              (unsigned long)nx, (unsigned long)model_num_states(in->model));
        return 0;
    }
    return 1;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    Instance *in = (Instance *)c;
    if (!check_states(in, F_SetContinuousStates, x, nx)) return fmi2Error;
    if (model_set_states(in->model, x, in->msg)) return model_error(in, "fmi2SetContinuousStates");
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    Instance *in = (Instance *)c;
    if (!check_states(in, F_GetDerivatives, derivatives, nx)) return fmi2Error;
    model_get_derivatives(in->model, derivatives);
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    Instance *in = (Instance *)c;
    (void)eventIndicators;
    if (!in || !allowed(in, F_GetEventIndicators)) return fmi2Error;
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
    if (!check_states(in, F_GetContinuousStates, x, nx)) return fmi2Error;
    model_get_states(in->model, x);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    Instance *in = (Instance *)c;
    if (!check_states(in, F_GetNominalsOfContinuousStates, x_nominal, nx)) return fmi2Error;
    model_get_nominals(in->model, x_nominal);
    return fmi2OK;
}
