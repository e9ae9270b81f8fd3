/* What a model gives the FMI 2.0 core (fmi2_core.c): the core handles the FMI calls, the
 * instance's life cycle, logging, the resource URI, the GUID and the FMU state buffers;
 * the model holds its variables and physics.  One model per compiled binary (the soil,
 * or the platform); the binary reads the model's data from the FMU's resources, so one
 * binary serves every model of that kind.
 *
 * Every model function that can fail writes a message into msg (at most MODEL_MSG bytes)
 * and returns a non-zero code; the core logs it and returns fmi2Error.  A failed call
 * changes nothing (a failed step: the core restores the model's state from before it).
 */
#ifndef SSI_MODEL_H
#define SSI_MODEL_H

#include <stddef.h>

#define MODEL_MSG 512

/* Functions of the engine that are not the FMI API: hidden from the host, so that a host
 * that loads two FMUs with RTLD_GLOBAL cannot run one's model_load for the other's (the
 * engines are also compiled with -fvisibility=hidden; this keeps them hidden when a tool
 * rebuilds the binary from sources/ without that flag). */
#if defined(__GNUC__) && !defined(_WIN32)
#define SSI_HIDDEN __attribute__((visibility("hidden")))
#else
#define SSI_HIDDEN
#endif

/* phases in which a variable is set (fixed parameters only before initialization) */
typedef enum {
    PHASE_INSTANTIATED = 0, /* after fmi2Instantiate */
    PHASE_INITIALIZATION,   /* between enter and exit initialization mode */
    PHASE_RUNNING,          /* stepping (CS) or event/continuous-time mode (ME) */
    PHASE_TERMINATED
} ModelPhase;

typedef struct Model Model;

/* Read the model from the resource folder dir (a plain path); NULL on failure (msg).
 * guid: the modelDescription's GUID the FMU was built with, written into the resources. */
SSI_HIDDEN Model *model_load(const char *dir, char *msg);
SSI_HIDDEN void model_free(Model *m);
SSI_HIDDEN const char *model_guid(const Model *m);
/* What the core logs (fmi2OK, when logging is on) after instantiation, or NULL. */
SSI_HIDDEN const char *model_info(const Model *m);
SSI_HIDDEN unsigned model_num_variables(const Model *m);

/* Real variables by value reference (checked by the core: vr < model_num_variables). */
SSI_HIDDEN int model_get_real(Model *m, unsigned vr, double *value, char *msg);
SSI_HIDDEN int model_set_real(Model *m, unsigned vr, double value, ModelPhase phase, char *msg);
/* input derivative of the given order (>= 1) of input vr (fmi2SetRealInputDerivatives) */
SSI_HIDDEN int model_set_input_derivative(Model *m, unsigned vr, int order, double value, char *msg);

/* Integer variables (the same value-reference space; other kinds are refused). */
SSI_HIDDEN int model_get_integer(Model *m, unsigned vr, int *value, char *msg);
SSI_HIDDEN int model_set_integer(Model *m, unsigned vr, int value, ModelPhase phase, char *msg);

/* The current time [s] (setup, after each step, fmi2SetTime). */
SSI_HIDDEN void model_set_time(Model *m, double t);
/* Check the parameters and prepare the run (fmi2ExitInitializationMode). */
SSI_HIDDEN int model_exit_initialization(Model *m, char *msg);

/* Co-simulation: advance from t by h > 0 (checked by the core).  0: done; > 0: done, with
 * a warning in msg (the core logs it with fmi2Warning and returns fmi2OK); < 0: refused
 * (msg), the core restores the state from before. */
SSI_HIDDEN int model_do_step(Model *m, double t, double h, char *msg);
/* Model exchange: the continuous states, their derivatives and nominals. */
SSI_HIDDEN size_t model_num_states(const Model *m);
SSI_HIDDEN void model_get_states(const Model *m, double *x);
SSI_HIDDEN int model_set_states(Model *m, const double *x, char *msg);
SSI_HIDDEN void model_get_derivatives(Model *m, double *dx);
SSI_HIDDEN void model_get_nominals(const Model *m, double *nominal);
/* start values (fmi2Reset, fmi2SetupExperiment's start time) */
SSI_HIDDEN void model_reset(Model *m);

/* Model exchange: the first time event after t (the speed profile's breakpoints): 1 and
 * *t_event if there is one, else 0. */
SSI_HIDDEN int model_next_event(const Model *m, double t, double *t_event);

/* The exact partial derivatives (fmi2GetDirectionalDerivative): dunknown = J dknown for
 * the unknowns (outputs, state derivatives) and knowns (inputs, states) given by value
 * reference; non-zero with a message if a value reference is not an unknown or a known. */
SSI_HIDDEN int model_directional_derivative(Model *m, const unsigned *unknown, size_t nu,
                                            const unsigned *known, size_t nk,
                                            const double *dknown, double *dunknown, char *msg);

/* FMU state: everything that evolves, as doubles (model_state_size of them). */
SSI_HIDDEN size_t model_state_size(const Model *m);
SSI_HIDDEN void model_state_save(const Model *m, double *buf);
SSI_HIDDEN int model_state_restore(Model *m, const double *buf, char *msg);

#endif
