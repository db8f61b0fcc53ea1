/*
 * model_api.h - what a model provides to the shared FMI 2.0 glue (glue*.c), and what it may call.
 *
 * A model is one folder models/<name>/ with model.toml (identity and every variable) and model.c.
 * The build (tools/build_fmu.py) generates model_vars.h / model_vars.c from model.toml: the value refs as
 * VR_<name> constants (arrays: VR_<name> is the first element, N_<name> the count), the identity
 * macros and the variable table MODEL_VARS that the glue checks every call against; and model_access.h,
 * the get/set accessors, from each variable's `field` (the ModelState member holding it). So the XML
 * and the C code can never disagree.
 *
 * model.c then
 *   1. defines `struct ModelState` - EVERYTHING the model remembers: parameters, inputs, states,
 *      counters. It must be plain data (no pointers: strings are char arrays), because the glue
 *      copies it with memcpy for fmi2GetFMUstate and serializes its bytes;
 *   2. includes "model_access.h" after it and defines compute_real() (compute_integer(), ...) for the
 *      variables model.toml declares `computed = true` (outputs that are functions of the state);
 *   3. defines `const ModelDef MODEL_DEF` with the callbacks below, the accessors as MODEL_ACCESSORS.
 *
 * The glue does all FMI bookkeeping before a callback runs: the state machine, null pointers, unknown
 * value references, the variable's type, causality and variability, NaN/infinite Reals and the
 * min/max of model.toml. Start values from model.toml are applied through the model's setters at
 * fmi2Instantiate and fmi2Reset (the struct is zeroed first), so they are never repeated in C.
 * Time is kept by the glue as integer nanoseconds; the model only sees t and dt of each step.
 *
 * Every callback returns fmi2OK, fmi2Warning, fmi2Discard (step: could not be completed, the master may
 * restore a state and retry) or fmi2Error, and says why through model_log().
 */
#ifndef RPSDT_MODEL_API_H
#define RPSDT_MODEL_API_H

#include "fmi2_abi.h"

typedef struct ModelState ModelState; /* defined by the model in model.c */
typedef struct ModelEnv ModelEnv;     /* the FMU instance, owned by the glue; opaque to the model */

typedef enum { MODEL_REAL, MODEL_INTEGER, MODEL_BOOLEAN, MODEL_STRING } ModelType;

/* One row of the generated variable table (one scalar; arrays have one row per element). */
typedef struct {
    const char *name;        /* as in modelDescription.xml, e.g. "F_c" or "hose_x[3]" */
    fmi2ValueReference vr;
    ModelType type;
    const char *causality;   /* "parameter", "input", "output", "local", ... (for messages) */
    const char *variability; /* "fixed", "tunable", "continuous", "discrete", "constant" */
    int settable_init;       /* may be set in instantiated and initializationMode */
    int settable_step;       /* may be set in stepComplete (inputs and tunable parameters) */
    int has_min, has_max;
    double min, max;         /* Real and Integer bounds from model.toml, inclusive */
    int has_start;
    double start_real;       /* Real */
    int start_int;           /* Integer and Boolean */
    const char *start_string;
} ModelVar;

typedef struct {
    size_t state_size; /* sizeof(ModelState) */

    /* Optional. Compute everything that follows from parameters and inputs (initial states, outputs)
     * and check their consistency. Called at fmi2ExitInitializationMode, and in initializationMode
     * before a get when something was set since, so it must be idempotent. */
    fmi2Status (*initialize)(ModelState *s, ModelEnv *env);

    /* Required. Advance from time t (s) by dt (s, > 0, a whole number of nanoseconds), inputs held
     * constant over the step. On fmi2Discard/fmi2Error the glue does not advance its time. */
    fmi2Status (*step)(ModelState *s, double t, double dt, ModelEnv *env);

    /* Accessors, called only with a value reference of that type from the table (NULL if the model
     * has no variable of that type). Getters may compute values (e.g. an output from the state). */
    fmi2Status (*get_real)(const ModelState *s, fmi2ValueReference vr, double *value);
    fmi2Status (*set_real)(ModelState *s, fmi2ValueReference vr, double value, ModelEnv *env);
    fmi2Status (*get_integer)(const ModelState *s, fmi2ValueReference vr, int *value);
    fmi2Status (*set_integer)(ModelState *s, fmi2ValueReference vr, int value, ModelEnv *env);
    fmi2Status (*get_boolean)(const ModelState *s, fmi2ValueReference vr, int *value);
    fmi2Status (*set_boolean)(ModelState *s, fmi2ValueReference vr, int value, ModelEnv *env);
    /* Optional (model.toml [model] can_interpolate_inputs = true): fmi2SetRealInputDerivatives for one
     * Real input vr of derivative order >= 1. The model keeps the derivative in ModelState and applies
     * u(t) = u + du/dt (t - t_step_start) inside its following steps (a first-order hold); it keeps it
     * until it is set again. Called only for vr of a Real input. */
    fmi2Status (*set_real_derivative)(ModelState *s, fmi2ValueReference vr, int order, double value, ModelEnv *env);
    /* The returned string must live in ModelState (or be a literal). */
    fmi2Status (*get_string)(const ModelState *s, fmi2ValueReference vr, const char **value);
    fmi2Status (*set_string)(ModelState *s, fmi2ValueReference vr, const char *value, ModelEnv *env);
} ModelDef;

/* Provided by the model. */
extern const ModelDef MODEL_DEF;

/* Provided by the generated model_vars.c. */
extern const ModelVar MODEL_VARS[];
extern const size_t MODEL_N_VARS;
extern const int MODEL_VR_INDEX[];     /* vr -> row of MODEL_VARS, -1 if unused */
extern const size_t MODEL_VR_INDEX_SIZE; /* entries of MODEL_VR_INDEX: the largest vr + 1 */
extern const char MODEL_VR_RANGES[];   /* the valid value references as text, e.g. "0..10" */

/* Provided by the glue: log a message through the environment's logger, with the instance name.
 * Category follows the status (fmi2OK -> logEvents); fmi2Error is always logged. */
#if defined(__GNUC__) || defined(__clang__)
__attribute__((format(printf, 3, 4)))
#endif
void model_log(ModelEnv *env, fmi2Status status, const char *fmt, ...);

/* Split a communication step dt into n = ceil(dt/h) equal substeps of length *sub <= h (at least one).
 * Returns fmi2Error, logged with dt and h, when that needs more than 1e9 substeps (a unit mistake). */
fmi2Status model_substeps(ModelEnv *env, double dt, double h, long *n, double *sub);

/* Add n substeps to a diagnostic counter, saturating at INT_MAX. */
void model_count_substeps(int *counter, long n);

/* A vr in [first, first + count): for array variables, e.g. IN_ARRAY(vr, VR_hose_x, N_hose_x). */
#define IN_ARRAY(vr, first, count) \
    ((fmi2ValueReference)((vr) - (fmi2ValueReference)(first)) < (fmi2ValueReference)(count))

#include "model_vars.h"

#endif /* RPSDT_MODEL_API_H */
