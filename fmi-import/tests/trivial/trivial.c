/*
 * Trivial: the smallest FMI 2.0 Co-Simulation FMU we could write, used as a
 * cost baseline for the importer (a DoStep that does next to nothing) and to
 * test the importer against an FMU whose behaviour is known exactly.
 *
 *   x  (vr 0, Real output)  = the current time
 *   u  (vr 1, Real input)   = whatever was set, start 0
 *
 * fmi2DoStep(t, h) only adds h to the time. The state is (time, u): it can
 * be saved, restored and serialised as 16 bytes plus a 4-byte tag.
 * Misuse (unknown value references, a negative step, a wrong GUID, a
 * wrongly sized serialised state, ...) is answered with fmi2Error and a log
 * message, never with undefined behaviour.
 *
 * Written for the wheelbot fmi-import tests; the FMI types are declared
 * here by hand (the "default" types platform) so no headers are needed.
 */
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum {
    fmi2DoStepStatus,
    fmi2PendingStatus,
    fmi2LastSuccessfulTime,
    fmi2Terminated
} fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status,
                                   fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))
#define GUID "{7c1f0a52-trivial-fmu-wheelbot-0001}"
#define VR_X 0u
#define VR_U 1u
#define STATE_TAG 0x54525631u /* "TRV1" */

typedef struct {
    double time;
    double u;
} State;

typedef struct {
    State s;
    char *name;
    fmi2CallbackFunctions cb;
    int logging_on;
    int initialized;
} Trivial;

typedef struct {
    unsigned int tag;
    State s;
} SavedState;

#define LOG(c, status, category, ...)                                            \
    do {                                                                         \
        if ((c)->logging_on || (status) >= fmi2Error)                            \
            (c)->cb.logger((c)->cb.componentEnvironment, (c)->name, (status),    \
                           (category), __VA_ARGS__);                             \
    } while (0)

#define COMPONENT(fn)                                                            \
    Trivial *c = (Trivial *)component;                                           \
    if (c == NULL)                                                               \
        return fmi2Error;

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn,
                                      size_t nCategories, const fmi2String categories[])
{
    COMPONENT(fmi2SetDebugLogging);
    (void)nCategories;
    (void)categories;
    c->logging_on = loggingOn != 0;
    return fmi2OK;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                     fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                     const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->logger == NULL)
        return NULL;
    const char *name = instanceName ? instanceName : "?";
    if (fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          "Trivial is Co-Simulation only, got fmuType %d", (int)fmuType);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, GUID) != 0) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          "wrong GUID %s, expected %s", fmuGUID ? fmuGUID : "(null)", GUID);
        return NULL;
    }
    Trivial *c = calloc(1, sizeof *c);
    if (c == NULL)
        return NULL;
    c->name = malloc(strlen(name) + 1);
    if (c->name == NULL) {
        free(c);
        return NULL;
    }
    strcpy(c->name, name);
    memcpy(&c->cb, functions, sizeof c->cb);
    c->logging_on = loggingOn != 0;
    LOG(c, fmi2OK, "logAll", "instantiated %s: %d variables, start time %.1f, %s", name, 2,
        0.0, "ok");
    return c;
}

EXPORT void fmi2FreeInstance(fmi2Component component)
{
    Trivial *c = (Trivial *)component;
    if (c == NULL)
        return;
    free(c->name);
    free(c);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined,
                                      fmi2Real tolerance, fmi2Real startTime,
                                      fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    COMPONENT(fmi2SetupExperiment);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    c->s.time = startTime;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component component)
{
    COMPONENT(fmi2EnterInitializationMode);
    return fmi2OK;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component component)
{
    COMPONENT(fmi2ExitInitializationMode);
    c->initialized = 1;
    return fmi2OK;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component component)
{
    COMPONENT(fmi2Terminate);
    LOG(c, fmi2OK, "logAll", "terminated at t=%g", c->s.time);
    return fmi2OK;
}

EXPORT fmi2Status fmi2Reset(fmi2Component component)
{
    COMPONENT(fmi2Reset);
    c->s.time = 0.0;
    c->s.u = 0.0;
    c->initialized = 0;
    return fmi2OK;
}

static fmi2Status bad_vr(Trivial *c, const char *fn, fmi2ValueReference vr)
{
    LOG(c, fmi2Error, "logStatusError", "%s: unknown value reference %u", fn, vr);
    return fmi2Error;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                              fmi2Real value[])
{
    COMPONENT(fmi2GetReal);
    if (nvr > 0 && (vr == NULL || value == NULL))
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_X)
            value[i] = c->s.time;
        else if (vr[i] == VR_U)
            value[i] = c->s.u;
        else
            return bad_vr(c, "fmi2GetReal", vr[i]);
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                              const fmi2Real value[])
{
    COMPONENT(fmi2SetReal);
    if (nvr > 0 && (vr == NULL || value == NULL))
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_U)
            c->s.u = value[i];
        else
            return bad_vr(c, "fmi2SetReal", vr[i]);
    }
    return fmi2OK;
}

#define NO_VARIABLES(fn, type)                                                      \
    EXPORT fmi2Status fn(fmi2Component component, const fmi2ValueReference vr[],    \
                         size_t nvr, type value[])                                  \
    {                                                                               \
        COMPONENT(fn);                                                              \
        (void)value;                                                                \
        return nvr == 0 ? fmi2OK : bad_vr(c, #fn, vr ? vr[0] : 0);                  \
    }

NO_VARIABLES(fmi2GetInteger, fmi2Integer)
NO_VARIABLES(fmi2GetBoolean, fmi2Boolean)
NO_VARIABLES(fmi2GetString, fmi2String)
NO_VARIABLES(fmi2SetInteger, const fmi2Integer)
NO_VARIABLES(fmi2SetBoolean, const fmi2Boolean)
NO_VARIABLES(fmi2SetString, const fmi2String)

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    COMPONENT(fmi2GetFMUstate);
    if (state == NULL)
        return fmi2Error;
    SavedState *saved = *state;
    if (saved == NULL) {
        saved = malloc(sizeof *saved);
        if (saved == NULL)
            return fmi2Error;
        saved->tag = STATE_TAG;
        *state = saved;
    }
    saved->s = c->s;
    return fmi2OK;
}

static SavedState *checked(Trivial *c, fmi2FMUstate state)
{
    SavedState *saved = state;
    if (saved == NULL || saved->tag != STATE_TAG) {
        LOG(c, fmi2Error, "logStatusError", "not a state of this FMU");
        return NULL;
    }
    return saved;
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state)
{
    COMPONENT(fmi2SetFMUstate);
    SavedState *saved = checked(c, state);
    if (saved == NULL)
        return fmi2Error;
    c->s = saved->s;
    return fmi2OK;
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    COMPONENT(fmi2FreeFMUstate);
    if (state == NULL)
        return fmi2Error;
    if (*state != NULL) {
        ((SavedState *)*state)->tag = 0;
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state,
                                             size_t *size)
{
    COMPONENT(fmi2SerializedFMUstateSize);
    if (size == NULL || checked(c, state) == NULL)
        return fmi2Error;
    *size = sizeof(unsigned int) + sizeof(State);
    return fmi2OK;
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state,
                                        fmi2Byte bytes[], size_t size)
{
    COMPONENT(fmi2SerializeFMUstate);
    SavedState *saved = checked(c, state);
    if (saved == NULL || bytes == NULL || size != sizeof(unsigned int) + sizeof(State))
        return fmi2Error;
    unsigned int tag = STATE_TAG;
    memcpy(bytes, &tag, sizeof tag);
    memcpy(bytes + sizeof tag, &saved->s, sizeof saved->s);
    return fmi2OK;
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte bytes[],
                                          size_t size, fmi2FMUstate *state)
{
    COMPONENT(fmi2DeSerializeFMUstate);
    unsigned int tag = 0;
    if (state == NULL)
        return fmi2Error;
    if (bytes == NULL || size != sizeof tag + sizeof(State)) {
        LOG(c, fmi2Error, "logStatusError", "serialized state has %zu bytes, expected %zu",
            size, sizeof tag + sizeof(State));
        return fmi2Error;
    }
    memcpy(&tag, bytes, sizeof tag);
    if (tag != STATE_TAG) {
        LOG(c, fmi2Error, "logStatusError", "serialized state has a wrong tag 0x%08x", tag);
        return fmi2Error;
    }
    SavedState *saved = *state;
    if (saved == NULL) {
        saved = malloc(sizeof *saved);
        if (saved == NULL)
            return fmi2Error;
        *state = saved;
    }
    saved->tag = STATE_TAG;
    memcpy(&saved->s, bytes + sizeof tag, sizeof saved->s);
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component component,
                                               const fmi2ValueReference vUnknown_ref[],
                                               size_t nUnknown,
                                               const fmi2ValueReference vKnown_ref[],
                                               size_t nKnown, const fmi2Real dvKnown[],
                                               fmi2Real dvUnknown[])
{
    COMPONENT(fmi2GetDirectionalDerivative);
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    LOG(c, fmi2Error, "logStatusError", "directional derivatives are not provided");
    return fmi2Error;
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component component,
                                              const fmi2ValueReference vr[], size_t nvr,
                                              const fmi2Integer order[],
                                              const fmi2Real value[])
{
    COMPONENT(fmi2SetRealInputDerivatives);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    LOG(c, fmi2Error, "logStatusError", "input derivatives are not supported");
    return fmi2Error;
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component,
                                               const fmi2ValueReference vr[], size_t nvr,
                                               const fmi2Integer order[], fmi2Real value[])
{
    COMPONENT(fmi2GetRealOutputDerivatives);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    LOG(c, fmi2Error, "logStatusError", "output derivatives are not supported");
    return fmi2Error;
}

EXPORT fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                             fmi2Real communicationStepSize,
                             fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    COMPONENT(fmi2DoStep);
    (void)currentCommunicationPoint;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!c->initialized) {
        LOG(c, fmi2Error, "logStatusError", "fmi2DoStep before initialization");
        return fmi2Error;
    }
    if (!(communicationStepSize >= 0.0)) {
        LOG(c, fmi2Error, "logStatusError", "negative step size %g", communicationStepSize);
        return fmi2Error;
    }
    c->s.time += communicationStepSize;
    return fmi2OK;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component component)
{
    COMPONENT(fmi2CancelStep);
    return fmi2Error; /* DoStep never returns fmi2Pending */
}

EXPORT fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s,
                                fmi2Status *value)
{
    COMPONENT(fmi2GetStatus);
    (void)s;
    (void)value;
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s,
                                    fmi2Real *value)
{
    COMPONENT(fmi2GetRealStatus);
    if (s != fmi2LastSuccessfulTime || value == NULL)
        return fmi2Discard;
    *value = c->s.time;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s,
                                       fmi2Integer *value)
{
    COMPONENT(fmi2GetIntegerStatus);
    (void)s;
    (void)value;
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s,
                                       fmi2Boolean *value)
{
    COMPONENT(fmi2GetBooleanStatus);
    if (s != fmi2Terminated || value == NULL)
        return fmi2Discard;
    *value = 0;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s,
                                      fmi2String *value)
{
    COMPONENT(fmi2GetStringStatus);
    (void)s;
    (void)value;
    return fmi2Discard;
}
