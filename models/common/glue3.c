/*
 * glue3.c - the FMI 3.0 co-simulation interface of every rpsdt-cosim FMU, over the FMI 2.0 core.
 *
 * Built only for an FMI 3.0 FMU (tools/build_fmu.py --fmi 3 compiles with RPSDT_FMI3, which keeps the
 * fmi2* functions of glue*.c inside the library). Each FMI 3.0 call maps onto the core function with
 * the same meaning (FMI 3.0 section 4, compared with FMI 2.0 section 4.2), so the model, its variable
 * table, the state machine, the integer-nanosecond clock and every check are the same code in both
 * builds, and the two give bit-identical results:
 *
 *   fmi3InstantiateCoSimulation  -> fmi2Instantiate (with calloc/free and a logger that forwards to
 *                                   logMessage; instantiationToken is checked as the GUID)
 *   fmi3EnterInitializationMode  -> fmi2SetupExperiment + fmi2EnterInitializationMode
 *   fmi3DoStep                   -> fmi2DoStep; never an event, an early return or a request to stop
 *   Float64, Int32, Boolean, String get/set -> Real, Integer, Boolean, String (scalars only)
 *   FMU states                   -> the core's, serialized the same way
 *
 * The FMUs declare no event mode, no intermediate update and no early return; the functions for those,
 * for Model Exchange, Scheduled Execution, clocks, derivatives and the other value types refuse with
 * fmi3Error and a message. Messages of the core keep the FMI 2.0 function names they come from.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_abi.h"
#include "glue_internal.h"

/* The core's arrays are passed through unchanged where the element types have the same size. */
typedef char check_vr_size[sizeof(fmi2ValueReference) == sizeof(fmi3ValueReference) ? 1 : -1];
typedef char check_int_size[sizeof(fmi2Integer) == sizeof(fmi3Int32) ? 1 : -1];

typedef struct {
    fmi2CallbackFunctions cb; /* what the core is given; cb.componentEnvironment points back here */
    fmi3LogMessageCallback log;
    fmi3InstanceEnvironment env;
    fmi2Component core;
} Instance3;

static fmi2Component core(fmi3Instance instance) {
    return instance == NULL ? NULL : ((Instance3 *)instance)->core;
}

/* The core's printf-style logger, forwarded as one finished message (FMI 3.0 logMessage has no format). */
static void forward_log(fmi2ComponentEnvironment env, fmi2String instanceName, fmi2Status status,
                        fmi2String category, fmi2String message, ...) {
    const Instance3 *in = (const Instance3 *)env;
    char text[2048];
    va_list ap;
    (void)instanceName; /* the importer knows which instance it gave this logMessage to */
    if (in == NULL || in->log == NULL) return;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message, ap);
    va_end(ap);
    in->log(in->env, (fmi3Status)status, category, text);
}

static fmi3Status refuse(fmi3Instance instance, const char *fmt, ...) {
    const Instance3 *in = (const Instance3 *)instance;
    char text[1024];
    va_list ap;
    if (in == NULL || in->log == NULL) return fmi3Error;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    in->log(in->env, fmi3Error, "logStatusError", text);
    return fmi3Error;
}

static void *allocate(size_t n, size_t size) { return calloc(n, size); }

/* ---- lifecycle ------------------------------------------------------------------------------------ */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    return (fmi3Status)fmi2SetDebugLogging(core(instance), loggingOn, nCategories, categories);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance3 *in = (Instance3 *)calloc(1, sizeof *in);
    const fmi2CallbackFunctions cb = {forward_log, allocate, free, NULL, in}; /* its members are const */
    (void)earlyReturnAllowed;           /* it never returns early, so it may be allowed to */
    (void)requiredIntermediateVariables; /* refused below: there is no intermediate update */
    (void)intermediateUpdate;
    if (in == NULL) return NULL;
    memcpy(&in->cb, &cb, sizeof cb);
    in->log = logMessage;
    in->env = instanceEnvironment;
    if (eventModeUsed || nRequiredIntermediateVariables > 0) {
        refuse(in, "fmi3InstantiateCoSimulation: %s has no event mode and no intermediate update (hasEventMode and "
               "providesIntermediateUpdate are false): instantiate it with eventModeUsed = false and no required "
               "intermediate variables", MODEL_IDENTIFIER);
        free(in);
        return NULL;
    }
    in->core = fmi2Instantiate(instanceName, fmi2CoSimulation, instantiationToken, resourcePath, &in->cb, visible,
                               loggingOn);
    if (in->core == NULL) { /* the core said why */
        free(in);
        return NULL;
    }
    return in;
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (instance == NULL) return;
    fmi2FreeInstance(core(instance));
    free(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    fmi2Status st = fmi2SetupExperiment(core(instance), toleranceDefined, tolerance, startTime, stopTimeDefined,
                                        stopTime);
    return (fmi3Status)(st > fmi2Warning ? st : fmi2EnterInitializationMode(core(instance)));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    return (fmi3Status)fmi2ExitInitializationMode(core(instance));
}

fmi3Status fmi3Terminate(fmi3Instance instance) { return (fmi3Status)fmi2Terminate(core(instance)); }

fmi3Status fmi3Reset(fmi3Instance instance) { return (fmi3Status)fmi2Reset(core(instance)); }

/* ---- values: the core's four types, scalars only ----------------------------------------------------- */

static fmi3Status check_scalars(fmi3Instance instance, const char *fn, size_t nvr, size_t nValues) {
    if (nvr == nValues) return fmi3OK;
    return refuse(instance, "%s: nValues = %zu but %zu value references: every variable of %s is a scalar", fn,
                  nValues, nvr, MODEL_IDENTIFIER);
}

#define VALUE_CALL(fn, call)                                                                          \
    do {                                                                                              \
        if (check_scalars(instance, fn, nValueReferences, nValues) != fmi3OK) return fmi3Error;      \
        return (fmi3Status)(call);                                                                    \
    } while (0)

/* time (the independent variable, MODEL_TIME_VR) is the core's clock; everything else the core's values */
fmi3Status fmi3GetFloat64(FMI3_VRS, fmi3Float64 values[], size_t nValues) {
    size_t i;
    for (i = 0; i < nValueReferences && valueReferences != NULL; ++i) {
        if (valueReferences[i] == MODEL_TIME_VR) break;
    }
    if (valueReferences == NULL || i == nValueReferences) {
        VALUE_CALL("fmi3GetFloat64", fmi2GetReal(core(instance), valueReferences, nValueReferences, values));
    }
    if (check_scalars(instance, "fmi3GetFloat64", nValueReferences, nValues) != fmi3OK) return fmi3Error;
    if (core(instance) == NULL || values == NULL) return refuse(instance, "fmi3GetFloat64: values is NULL");
    for (i = 0; i < nValueReferences; ++i) {
        if (valueReferences[i] == MODEL_TIME_VR) {
            values[i] = glue_time((const ModelEnv *)core(instance));
        } else if (fmi2GetReal(core(instance), &valueReferences[i], 1, &values[i]) > fmi2Warning) {
            return fmi3Error;
        }
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(FMI3_VRS, const fmi3Float64 values[], size_t nValues) {
    VALUE_CALL("fmi3SetFloat64", fmi2SetReal(core(instance), valueReferences, nValueReferences, values));
}
fmi3Status fmi3GetInt32(FMI3_VRS, fmi3Int32 values[], size_t nValues) {
    VALUE_CALL("fmi3GetInt32",
               fmi2GetInteger(core(instance), valueReferences, nValueReferences, (fmi2Integer *)values));
}
fmi3Status fmi3SetInt32(FMI3_VRS, const fmi3Int32 values[], size_t nValues) {
    VALUE_CALL("fmi3SetInt32", fmi2SetInteger(core(instance), valueReferences, nValueReferences,
                                              (const fmi2Integer *)values));
}
fmi3Status fmi3GetString(FMI3_VRS, fmi3String values[], size_t nValues) {
    VALUE_CALL("fmi3GetString", fmi2GetString(core(instance), valueReferences, nValueReferences, values));
}
fmi3Status fmi3SetString(FMI3_VRS, const fmi3String values[], size_t nValues) {
    VALUE_CALL("fmi3SetString", fmi2SetString(core(instance), valueReferences, nValueReferences, values));
}

/* fmi3Boolean is a C bool, fmi2Boolean an int: one value at a time through the core. */
fmi3Status fmi3GetBoolean(FMI3_VRS, fmi3Boolean values[], size_t nValues) {
    size_t i;
    fmi2Boolean b;
    if (check_scalars(instance, "fmi3GetBoolean", nValueReferences, nValues) != fmi3OK) return fmi3Error;
    for (i = 0; i < nValueReferences; ++i) {
        fmi2Status st = fmi2GetBoolean(core(instance), &valueReferences[i], 1, &b);
        if (st > fmi2Warning) return (fmi3Status)st;
        values[i] = b != fmi2False;
    }
    return fmi3OK;
}
fmi3Status fmi3SetBoolean(FMI3_VRS, const fmi3Boolean values[], size_t nValues) {
    size_t i;
    if (check_scalars(instance, "fmi3SetBoolean", nValueReferences, nValues) != fmi3OK) return fmi3Error;
    for (i = 0; i < nValueReferences; ++i) {
        fmi2Boolean b = values[i] ? fmi2True : fmi2False;
        fmi2Status st = fmi2SetBoolean(core(instance), &valueReferences[i], 1, &b);
        if (st > fmi2Warning) return (fmi3Status)st;
    }
    return fmi3OK;
}

/* The types the models have no variables of: nothing to get or set (an empty call is fine). */
#define NO_SUCH_TYPE(T)                                                                                  \
    fmi3Status fmi3Get##T(FMI3_VRS, fmi3##T values[], size_t nValues) {                                  \
        (void)values, (void)nValues;                                                                     \
        if (nValueReferences == 0) return fmi3OK;                                                        \
        return refuse(instance, "fmi3Get" #T ": value reference %u is not a " #T " (%s has Float64, Int32, " \
                      "Boolean and String variables only)", (unsigned)valueReferences[0], MODEL_IDENTIFIER); \
    }                                                                                                    \
    fmi3Status fmi3Set##T(FMI3_VRS, const fmi3##T values[], size_t nValues) {                            \
        (void)values, (void)nValues;                                                                     \
        if (nValueReferences == 0) return fmi3OK;                                                        \
        return refuse(instance, "fmi3Set" #T ": value reference %u is not a " #T " (%s has Float64, Int32, " \
                      "Boolean and String variables only)", (unsigned)valueReferences[0], MODEL_IDENTIFIER); \
    }
NO_SUCH_TYPE(Float32) NO_SUCH_TYPE(Int8) NO_SUCH_TYPE(UInt8) NO_SUCH_TYPE(Int16) NO_SUCH_TYPE(UInt16)
NO_SUCH_TYPE(UInt32) NO_SUCH_TYPE(Int64) NO_SUCH_TYPE(UInt64)

fmi3Status fmi3GetBinary(FMI3_VRS, size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    if (nValueReferences == 0) return fmi3OK;
    return refuse(instance, "fmi3GetBinary: value reference %u is not a Binary (%s has none)",
                  (unsigned)valueReferences[0], MODEL_IDENTIFIER);
}
fmi3Status fmi3SetBinary(FMI3_VRS, const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    if (nValueReferences == 0) return fmi3OK;
    return refuse(instance, "fmi3SetBinary: value reference %u is not a Binary (%s has none)",
                  (unsigned)valueReferences[0], MODEL_IDENTIFIER);
}

/* ---- stepping ---------------------------------------------------------------------------------------- */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi2Status st;
    fmi2Real reached;
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL
        || lastSuccessfulTime == NULL) {
        return refuse(instance, "fmi3DoStep: eventHandlingNeeded, terminateSimulation, earlyReturn and "
                      "lastSuccessfulTime must not be NULL");
    }
    st = fmi2DoStep(core(instance), currentCommunicationPoint, communicationStepSize,
                    noSetFMUStatePriorToCurrentPoint ? fmi2True : fmi2False);
    *eventHandlingNeeded = false;
    *terminateSimulation = false;
    *earlyReturn = false;
    *lastSuccessfulTime = currentCommunicationPoint;
    /* the core's own clock: the end of the step, or where a discarded step left it */
    if (st <= fmi2Discard && fmi2GetRealStatus(core(instance), fmi2LastSuccessfulTime, &reached) == fmi2OK) {
        *lastSuccessfulTime = reached;
    }
    return (fmi3Status)st;
}

/* ---- FMU states: the core's ----------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return (fmi3Status)fmi2GetFMUstate(core(instance), FMUState);
}
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    return (fmi3Status)fmi2SetFMUstate(core(instance), FMUState);
}
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return (fmi3Status)fmi2FreeFMUstate(core(instance), FMUState);
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    return (fmi3Status)fmi2SerializedFMUstateSize(core(instance), FMUState, size);
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    return (fmi3Status)fmi2SerializeFMUstate(core(instance), FMUState, (fmi2Byte *)serializedState, size);
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    return (fmi3Status)fmi2DeSerializeFMUstate(core(instance), (const fmi2Byte *)serializedState, size, FMUState);
}

/* ---- what these FMUs do not offer ------------------------------------------------------------------------ */

#define REFUSE(what) return refuse(instance, "%s: %s", __func__, what)
#define NOT_DECLARED "not offered (see the capabilities in modelDescription.xml)"

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    if (logMessage != NULL) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: this FMU supports co-simulation only");
    }
    return NULL;
}
fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    return fmi3InstantiateModelExchange(instanceName, instantiationToken, resourcePath, visible, loggingOn,
                                        instanceEnvironment, logMessage);
}

/* the body of a clock function: nothing to do without clocks */
#define NO_CLOCKS(...) \
    { (void)valueReferences, (void)nValueReferences, __VA_ARGS__; REFUSE("this FMU has no clocks"); }

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { REFUSE("there is no event mode (hasEventMode = false)"); }
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    REFUSE("there is no event mode to leave (hasEventMode = false)");
}
fmi3Status fmi3GetClock(FMI3_VRS, fmi3Clock values[]) NO_CLOCKS((void)values)
fmi3Status fmi3SetClock(FMI3_VRS, const fmi3Clock values[]) NO_CLOCKS((void)values)
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    REFUSE("the dependencies are in modelDescription.xml (ModelStructure)");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
    size_t elementIndicesOfDependent[], fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
    fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    REFUSE("the dependencies are in modelDescription.xml (ModelStructure)");
}

#define NO_DERIVATIVE(name)                                                                                \
    fmi3Status name(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,          \
                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, \
                    fmi3Float64 sensitivity[], size_t nSensitivity) {                                       \
        (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;             \
        (void)sensitivity, (void)nSensitivity;                                                            \
        REFUSE("no derivatives are provided (providesDirectionalDerivatives and providesAdjointDerivatives " \
               "are false)");                                                                              \
    }
NO_DERIVATIVE(fmi3GetDirectionalDerivative)
NO_DERIVATIVE(fmi3GetAdjointDerivative)

fmi3Status fmi3GetOutputDerivatives(FMI3_VRS, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)valueReferences, (void)nValueReferences, (void)orders, (void)values, (void)nValues;
    REFUSE("no output derivatives (maxOutputDerivativeOrder = 0)");
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { REFUSE("there are no structural parameters"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { REFUSE("there are no structural parameters"); }

/* clocks and their intervals (Scheduled Execution and co-simulation with events) */
fmi3Status fmi3GetIntervalDecimal(FMI3_VRS, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
    NO_CLOCKS((void)intervals, (void)qualifiers)
fmi3Status fmi3GetIntervalFraction(FMI3_VRS, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
    NO_CLOCKS((void)counters, (void)resolutions, (void)qualifiers)
fmi3Status fmi3GetShiftDecimal(FMI3_VRS, fmi3Float64 shifts[]) NO_CLOCKS((void)shifts)
fmi3Status fmi3GetShiftFraction(FMI3_VRS, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
    NO_CLOCKS((void)counters, (void)resolutions)
fmi3Status fmi3SetIntervalDecimal(FMI3_VRS, const fmi3Float64 intervals[]) NO_CLOCKS((void)intervals)
fmi3Status fmi3SetIntervalFraction(FMI3_VRS, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
    NO_CLOCKS((void)counters, (void)resolutions)
fmi3Status fmi3SetShiftDecimal(FMI3_VRS, const fmi3Float64 shifts[]) NO_CLOCKS((void)shifts)
fmi3Status fmi3SetShiftFraction(FMI3_VRS, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
    NO_CLOCKS((void)counters, (void)resolutions)
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    REFUSE("this FMU supports co-simulation only");
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { REFUSE(NOT_DECLARED); }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    REFUSE("there is no event mode (hasEventMode = false)");
}

/* Model Exchange */
#define ME_ONLY "this FMU supports co-simulation only"
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { REFUSE(ME_ONLY); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    REFUSE(ME_ONLY);
}
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) { (void)time; REFUSE(ME_ONLY); }
#define ME_ARRAY(name, T)                                                                        \
    fmi3Status name(fmi3Instance instance, T x[], size_t n) { (void)x, (void)n; REFUSE(ME_ONLY); }
ME_ARRAY(fmi3SetContinuousStates, const fmi3Float64)
ME_ARRAY(fmi3GetContinuousStateDerivatives, fmi3Float64)
ME_ARRAY(fmi3GetEventIndicators, fmi3Float64)
ME_ARRAY(fmi3GetContinuousStates, fmi3Float64)
ME_ARRAY(fmi3GetNominalsOfContinuousStates, fmi3Float64)
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) { (void)n; REFUSE(ME_ONLY); }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) { (void)n; REFUSE(ME_ONLY); }
