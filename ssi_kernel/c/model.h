/* What a model gives the FMI 2.0 core (fmi2_core.c): the core handles the FMI calls, the
 * instance's life cycle, logging, the resource URI, the GUID and the FMU state buffers;
 * the model holds its variables and physics.  One model per compiled binary (the soil,
 * or the platform); the binary reads the model's data from the FMU's resources, so one
 * binary serves every model of that kind.
 *
 * Every model function that can fail writes a message into msg (at most MODEL_MSG bytes)
 * and returns a non-zero code; the core logs it and returns fmi2Error.  A failed call
 * changes nothing.
 */
#ifndef SSI_MODEL_H
#define SSI_MODEL_H

#include <stddef.h>

#define MODEL_MSG 512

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
Model *model_load(const char *dir, char *msg);
void model_free(Model *m);
const char *model_guid(const Model *m);
unsigned model_num_variables(const Model *m);

/* Real variables by value reference (checked by the core: vr < model_num_variables). */
int model_get_real(Model *m, unsigned vr, double *value, char *msg);
int model_set_real(Model *m, unsigned vr, double value, ModelPhase phase, char *msg);
/* input derivative of the given order (>= 1) of input vr (fmi2SetRealInputDerivatives) */
int model_set_input_derivative(Model *m, unsigned vr, int order, double value, char *msg);

/* Integer variables (the same value-reference space; other kinds are refused). */
int model_get_integer(Model *m, unsigned vr, int *value, char *msg);
int model_set_integer(Model *m, unsigned vr, int value, ModelPhase phase, char *msg);

/* The current time [s] (setup, after each step, fmi2SetTime). */
void model_set_time(Model *m, double t);
/* Check the parameters and prepare the run (fmi2ExitInitializationMode). */
int model_exit_initialization(Model *m, char *msg);

/* Co-simulation: advance from t by h > 0 (checked by the core). */
int model_do_step(Model *m, double t, double h, char *msg);
/* Model exchange: the continuous states, their derivatives and nominals. */
size_t model_num_states(const Model *m);
void model_get_states(const Model *m, double *x);
int model_set_states(Model *m, const double *x, char *msg);
void model_get_derivatives(Model *m, double *dx);
void model_get_nominals(const Model *m, double *nominal);
/* start values (fmi2Reset, fmi2SetupExperiment's start time) */
void model_reset(Model *m);

/* FMU state: everything that evolves, as doubles (model_state_size of them). */
size_t model_state_size(const Model *m);
void model_state_save(const Model *m, double *buf);
int model_state_restore(Model *m, const double *buf, char *msg);

#endif
