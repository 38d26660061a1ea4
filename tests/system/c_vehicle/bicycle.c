/*
 * CBicycle: a hand-written FMI 2.0 co-simulation FMU (not built by pythonfmu).
 *
 * Used by the tests to show that a third-party vehicle FMU can replace the pythonfmu
 * VehicleBicycle. Port names and units deliberately differ from ours (steering in degrees).
 *
 * Physics: 2-DOF linear bicycle model with global pose, states x = [vy, r, X, Y, psi]
 *   alpha_f = delta - (vy + a r)/vx,  alpha_r = -(vy - b r)/vx
 *   Fyf = Cf alpha_f,  Fyr = Cr alpha_r
 *   m (vy' + vx r) = Fyf + Fdist + Fyr
 *   Iz r'          = a (Fyf + Fdist) - b Fyr
 *   X' = vx cos psi - vy sin psi,  Y' = vx sin psi + vy cos psi,  psi' = r
 *   ay = (Fyf + Fdist + Fyr)/m
 * fmi2DoStep integrates with RK4 sub-steps of at most 0.5 ms, inputs held constant.
 *
 * Outputs are evaluated on demand from the current state and the current inputs, so the
 * direct-feedthrough outputs (front_force, front_slip, lat_acc) follow the inputs as
 * declared in ModelStructure.
 *
 * Fault injection (for the tests of the master's failure handling): two fixed parameters,
 *   fault_time (Real, s, default 1e300: never) and fault_kind (Integer, default 0):
 *   0  none: the model as above, bit for bit
 *   1  from fault_time on (FMU time >= fault_time) every output is NaN
 *   2  the first fmi2DoStep that ends after fault_time logs a reason (fmi2Discard,
 *      "tyre model left its valid range ...") and returns fmi2Discard; the step is not taken
 *   3  that fmi2DoStep returns fmi2Error without logging anything; the step is not taken
 *   4  from fault_time on the output pos_y is +infinity (every other output stays finite)
 * After the failed step of kinds 2 and 3 only fmi2Terminate, fmi2Reset and fmi2FreeInstance
 * are allowed. fmi2ExitInitializationMode refuses a fault_kind outside 0..4.
 *
 * Build: gcc -shared -fPIC -O2 -I<fmpy/c-code> -o CBicycle.so bicycle.c -lm
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MODEL_GUID "{6f3b2c1e-8d4a-4f5b-9c7e-1a2b3c4d5e6f}"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define MAX_SUBSTEP 0.5e-3

/* ---- value references (must match modelDescription.xml) ---- */
enum {
    VR_SPEED = 0,
    VR_MASS = 1,
    VR_INERTIA = 2,
    VR_LF = 3,
    VR_LR = 4,
    VR_CF = 5,
    VR_CR = 6,
    VR_FAULT_TIME = 7, /* Real */
    VR_FAULT_KIND = 8, /* Integer */

    VR_STEER_DEG = 10,
    VR_SIDE_FORCE = 11,

    VR_FRONT_FORCE = 20,
    VR_FRONT_SLIP = 21,
    VR_POS_X = 22,
    VR_POS_Y = 23,
    VR_HEADING = 24,
    VR_YAW_VEL = 25,
    VR_LAT_VEL = 26,
    VR_LAT_ACC = 27
};

enum { S_VY = 0, S_R, S_X, S_Y, S_PSI, N_STATES };

/* fault_kind values */
enum {
    FAULT_NONE = 0,
    FAULT_NAN_OUTPUTS = 1,
    FAULT_STEP_DISCARD = 2,
    FAULT_STEP_ERROR_SILENT = 3,
    FAULT_POS_Y_INF = 4,
    N_FAULT_KINDS
};

#define NEVER 1e300

typedef enum {
    MODE_INSTANTIATED,
    MODE_INITIALIZATION,
    MODE_STEP_COMPLETE,
    MODE_STEP_FAILED,
    MODE_TERMINATED
} Mode;

typedef struct {
    /* parameters */
    double speed, mass, inertia, lf, lr, cf, cr;
    /* fault injection parameters */
    double fault_time;
    int fault_kind;
    /* inputs */
    double steer_deg, side_force;
    /* states */
    double x[N_STATES];
    double time;

    Mode mode;
    int loggingOn;
    char *instanceName;
    fmi2CallbackFunctions cb;
} Model;

/* ------------------------------------------------------------------------------------------ */
/* helpers                                                                                    */
/* ------------------------------------------------------------------------------------------ */

static void logMsg(Model *m, fmi2Status status, const char *category, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    if (!m || !m->cb.logger) return;
    if (status == fmi2OK && !m->loggingOn) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof(buf), fmt, ap);
    va_end(ap);
    /* pass the message as an argument, never as a format string */
    m->cb.logger(m->cb.componentEnvironment, m->instanceName, status, category, "%s", buf);
}

static void *allocMem(const fmi2CallbackFunctions *cb, size_t n, size_t size) {
    if (cb && cb->allocateMemory) return cb->allocateMemory(n, size);
    return calloc(n, size);
}

static void freeMem(const fmi2CallbackFunctions *cb, void *p) {
    if (!p) return;
    if (cb && cb->freeMemory) cb->freeMemory(p);
    else free(p);
}

static void setDefaults(Model *m) {
    m->speed = 22.2222222;
    m->mass = 1700.0;
    m->inertia = 2500.0;
    m->lf = 1.44;
    m->lr = 1.448;
    m->cf = 60000.0;
    m->cr = 60000.0;
    m->fault_time = NEVER;
    m->fault_kind = FAULT_NONE;
    m->steer_deg = 0.0;
    m->side_force = 0.0;
    memset(m->x, 0, sizeof(m->x));
    m->time = 0.0;
}

typedef struct {
    double alpha_f, alpha_r, Fyf, Fyr, ay;
} Forces;

static Forces forces(const Model *m, const double *x, double delta, double Fdist) {
    Forces f;
    const double vx = m->speed, vy = x[S_VY], r = x[S_R];
    f.alpha_f = delta - (vy + m->lf * r) / vx;
    f.alpha_r = -(vy - m->lr * r) / vx;
    f.Fyf = m->cf * f.alpha_f;
    f.Fyr = m->cr * f.alpha_r;
    f.ay = (f.Fyf + Fdist + f.Fyr) / m->mass;
    return f;
}

static void derivatives(const Model *m, const double *x, double delta, double Fdist, double *dx) {
    const double vx = m->speed, vy = x[S_VY], r = x[S_R], psi = x[S_PSI];
    const Forces f = forces(m, x, delta, Fdist);
    dx[S_VY] = f.ay - vx * r;
    dx[S_R] = (m->lf * (f.Fyf + Fdist) - m->lr * f.Fyr) / m->inertia;
    dx[S_X] = vx * cos(psi) - vy * sin(psi);
    dx[S_Y] = vx * sin(psi) + vy * cos(psi);
    dx[S_PSI] = r;
}

static double steerRad(const Model *m) { return m->steer_deg * (M_PI / 180.0); }

static void rk4(const Model *m, double *x, double h, double delta, double Fdist) {
    double k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], xt[N_STATES];
    int i;
    derivatives(m, x, delta, Fdist, k1);
    for (i = 0; i < N_STATES; i++) xt[i] = x[i] + 0.5 * h * k1[i];
    derivatives(m, xt, delta, Fdist, k2);
    for (i = 0; i < N_STATES; i++) xt[i] = x[i] + 0.5 * h * k2[i];
    derivatives(m, xt, delta, Fdist, k3);
    for (i = 0; i < N_STATES; i++) xt[i] = x[i] + h * k3[i];
    derivatives(m, xt, delta, Fdist, k4);
    for (i = 0; i < N_STATES; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

static int isParameter(fmi2ValueReference vr) { return vr <= VR_FAULT_KIND; }

/* an output fault of this kind is active at the current FMU time */
static int outputFault(const Model *m, int kind) {
    return m->fault_kind == kind && m->time >= m->fault_time;
}

static double *realPtr(Model *m, fmi2ValueReference vr) {
    switch (vr) {
    case VR_SPEED: return &m->speed;
    case VR_MASS: return &m->mass;
    case VR_INERTIA: return &m->inertia;
    case VR_LF: return &m->lf;
    case VR_LR: return &m->lr;
    case VR_CF: return &m->cf;
    case VR_CR: return &m->cr;
    case VR_FAULT_TIME: return &m->fault_time;
    case VR_STEER_DEG: return &m->steer_deg;
    case VR_SIDE_FORCE: return &m->side_force;
    default: return NULL;
    }
}

static int getRealValue(Model *m, fmi2ValueReference vr, double *value) {
    double *p = realPtr(m, vr);
    Forces f;
    if (p) { *value = *p; return 1; }
    if (vr < VR_FRONT_FORCE || vr > VR_LAT_ACC) return 0;
    if (outputFault(m, FAULT_NAN_OUTPUTS)) { *value = NAN; return 1; }
    f = forces(m, m->x, steerRad(m), m->side_force);
    switch (vr) {
    case VR_FRONT_FORCE: *value = f.Fyf; return 1;
    case VR_FRONT_SLIP: *value = f.alpha_f; return 1;
    case VR_POS_X: *value = m->x[S_X]; return 1;
    case VR_POS_Y: *value = outputFault(m, FAULT_POS_Y_INF) ? INFINITY : m->x[S_Y]; return 1;
    case VR_HEADING: *value = m->x[S_PSI]; return 1;
    case VR_YAW_VEL: *value = m->x[S_R]; return 1;
    case VR_LAT_VEL: *value = m->x[S_VY]; return 1;
    case VR_LAT_ACC: *value = f.ay; return 1;
    default: return 0;
    }
}

/* declares Model *m from the component; fname only documents the caller */
#define CHECK_INSTANCE(c, fname)                                                          \
    Model *m = (Model *)(c);                                                              \
    if (!m) return fmi2Error;

static fmi2Status invalidState(Model *m, const char *fname) {
    logMsg(m, fmi2Error, "logStatusError", "%s: not allowed in the current state (%d).", fname,
           (int)m->mode);
    return fmi2Error;
}

static fmi2Status unsupported(fmi2Component c, const char *fname) {
    Model *m = (Model *)c;
    if (m) logMsg(m, fmi2Error, "logStatusError", "%s: not supported by CBicycle.", fname);
    return fmi2Error;
}

/* ------------------------------------------------------------------------------------------ */
/* common functions                                                                           */
/* ------------------------------------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    CHECK_INSTANCE(c, "fmi2SetDebugLogging")
    (void)nCategories;
    (void)categories;
    m->loggingOn = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Model *m;
    size_t len;
    (void)fmuResourceLocation;
    (void)visible;

    if (!functions || !functions->logger) return NULL;
    if (!instanceName || instanceName[0] == '\0') {
        functions->logger(functions->componentEnvironment, "CBicycle", fmi2Error, "logStatusError",
                          "fmi2Instantiate: missing instance name.");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "fmi2Instantiate: CBicycle supports co-simulation only.");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                          "logStatusError", "fmi2Instantiate: wrong GUID %s, expected %s.",
                          fmuGUID ? fmuGUID : "(null)", MODEL_GUID);
        return NULL;
    }

    m = (Model *)allocMem(functions, 1, sizeof(Model));
    if (!m) return NULL;
    memset(m, 0, sizeof(Model));
    m->cb = *functions; /* copy: the importer's struct need not outlive this call */
    len = strlen(instanceName);
    m->instanceName = (char *)allocMem(functions, len + 1, 1);
    if (!m->instanceName) {
        freeMem(functions, m);
        return NULL;
    }
    memcpy(m->instanceName, instanceName, len + 1);
    m->loggingOn = loggingOn ? 1 : 0;
    setDefaults(m);
    m->mode = MODE_INSTANTIATED;
    logMsg(m, fmi2OK, "logAll", "fmi2Instantiate: instance created.");
    return (fmi2Component)m;
}

void fmi2FreeInstance(fmi2Component c) {
    Model *m = (Model *)c;
    fmi2CallbackFunctions cb;
    if (!m) return;
    cb = m->cb;
    freeMem(&cb, m->instanceName);
    m->instanceName = NULL;
    freeMem(&cb, m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
    CHECK_INSTANCE(c, "fmi2SetupExperiment")
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (m->mode != MODE_INSTANTIATED) return invalidState(m, "fmi2SetupExperiment");
    m->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CHECK_INSTANCE(c, "fmi2EnterInitializationMode")
    if (m->mode != MODE_INSTANTIATED) return invalidState(m, "fmi2EnterInitializationMode");
    m->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    static const char *const names[7] = {"speed", "mass", "inertia", "lf", "lr", "cf", "cr"};
    double values[7];
    int i;
    CHECK_INSTANCE(c, "fmi2ExitInitializationMode")
    if (m->mode != MODE_INITIALIZATION) return invalidState(m, "fmi2ExitInitializationMode");
    values[0] = m->speed; values[1] = m->mass; values[2] = m->inertia; values[3] = m->lf;
    values[4] = m->lr; values[5] = m->cf; values[6] = m->cr;
    for (i = 0; i < 7; i++) {
        if (!(values[i] > 0.0) || !isfinite(values[i])) {
            logMsg(m, fmi2Error, "logStatusError",
                   "fmi2ExitInitializationMode: parameter %s must be finite and > 0, got %g.",
                   names[i], values[i]);
            return fmi2Error;
        }
    }
    if (m->fault_kind < FAULT_NONE || m->fault_kind >= N_FAULT_KINDS) {
        logMsg(m, fmi2Error, "logStatusError",
               "fmi2ExitInitializationMode: parameter fault_kind must be 0 (none), 1 (NaN outputs), "
               "2 (fmi2DoStep discards), 3 (fmi2DoStep fails silently) or 4 (pos_y infinite), got %d.",
               m->fault_kind);
        return fmi2Error;
    }
    if (m->fault_kind != FAULT_NONE && isnan(m->fault_time)) {
        logMsg(m, fmi2Error, "logStatusError",
               "fmi2ExitInitializationMode: parameter fault_time must not be NaN.");
        return fmi2Error;
    }
    memset(m->x, 0, sizeof(m->x));
    m->mode = MODE_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    CHECK_INSTANCE(c, "fmi2Terminate")
    if (m->mode != MODE_STEP_COMPLETE && m->mode != MODE_STEP_FAILED)
        return invalidState(m, "fmi2Terminate");
    m->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    CHECK_INSTANCE(c, "fmi2Reset")
    setDefaults(m);
    m->mode = MODE_INSTANTIATED;
    return fmi2OK;
}

/* ---- getters / setters ---- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    size_t i;
    CHECK_INSTANCE(c, "fmi2GetReal")
    if (nvr == 0) return fmi2OK;
    if (!vr || !value) return fmi2Error;
    if (m->mode == MODE_INSTANTIATED) return invalidState(m, "fmi2GetReal");
    for (i = 0; i < nvr; i++) {
        if (!getRealValue(m, vr[i], &value[i])) {
            logMsg(m, fmi2Error, "logStatusError", "fmi2GetReal: unknown value reference %u.",
                   (unsigned)vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    size_t i;
    CHECK_INSTANCE(c, "fmi2SetReal")
    if (nvr == 0) return fmi2OK;
    if (!vr || !value) return fmi2Error;
    if (m->mode == MODE_TERMINATED) return invalidState(m, "fmi2SetReal");
    for (i = 0; i < nvr; i++) {
        double *p = realPtr(m, vr[i]);
        if (!p) {
            logMsg(m, fmi2Error, "logStatusError",
                   "fmi2SetReal: value reference %u is unknown or not settable.", (unsigned)vr[i]);
            return fmi2Error;
        }
        if (isParameter(vr[i]) && m->mode != MODE_INSTANTIATED &&
            m->mode != MODE_INITIALIZATION) {
            logMsg(m, fmi2Error, "logStatusError",
                   "fmi2SetReal: fixed parameter %u cannot be changed after initialization.",
                   (unsigned)vr[i]);
            return fmi2Error;
        }
        *p = value[i];
    }
    return fmi2OK;
}

static fmi2Status noVariables(fmi2Component c, size_t nvr, const char *fname) {
    CHECK_INSTANCE(c, fname)
    if (nvr == 0) return fmi2OK;
    logMsg(m, fmi2Error, "logStatusError", "%s: CBicycle has no variables of this type.", fname);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    size_t i;
    CHECK_INSTANCE(c, "fmi2GetInteger")
    if (nvr == 0) return fmi2OK;
    if (!vr || !value) return fmi2Error;
    if (m->mode == MODE_INSTANTIATED) return invalidState(m, "fmi2GetInteger");
    for (i = 0; i < nvr; i++) {
        if (vr[i] != VR_FAULT_KIND) {
            logMsg(m, fmi2Error, "logStatusError", "fmi2GetInteger: unknown value reference %u.",
                   (unsigned)vr[i]);
            return fmi2Error;
        }
        value[i] = m->fault_kind;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr; (void)value;
    return noVariables(c, nvr, "fmi2GetBoolean");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr; (void)value;
    return noVariables(c, nvr, "fmi2GetString");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    size_t i;
    CHECK_INSTANCE(c, "fmi2SetInteger")
    if (nvr == 0) return fmi2OK;
    if (!vr || !value) return fmi2Error;
    if (m->mode == MODE_TERMINATED) return invalidState(m, "fmi2SetInteger");
    for (i = 0; i < nvr; i++) {
        if (vr[i] != VR_FAULT_KIND) {
            logMsg(m, fmi2Error, "logStatusError",
                   "fmi2SetInteger: value reference %u is unknown or not settable.", (unsigned)vr[i]);
            return fmi2Error;
        }
        if (m->mode != MODE_INSTANTIATED && m->mode != MODE_INITIALIZATION) {
            logMsg(m, fmi2Error, "logStatusError",
                   "fmi2SetInteger: fixed parameter %u cannot be changed after initialization.",
                   (unsigned)vr[i]);
            return fmi2Error;
        }
        m->fault_kind = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr; (void)value;
    return noVariables(c, nvr, "fmi2SetBoolean");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr; (void)value;
    return noVariables(c, nvr, "fmi2SetString");
}

/* ---- FMU state (canGetAndSetFMUstate="false") ---- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate; (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    (void)FMUstate; (void)serializedState; (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    (void)serializedState; (void)size; (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}

/* ---- directional derivatives (providesDirectionalDerivative="false") ---- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* ------------------------------------------------------------------------------------------ */
/* model exchange functions: not provided (co-simulation only), exported as error stubs       */
/* ------------------------------------------------------------------------------------------ */

fmi2Status fmi2EnterEventMode(fmi2Component c) { return unsupported(c, "fmi2EnterEventMode"); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    (void)eventInfo;
    return unsupported(c, "fmi2NewDiscreteStates");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    return unsupported(c, "fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return unsupported(c, "fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    return unsupported(c, "fmi2SetTime");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    return unsupported(c, "fmi2SetContinuousStates");
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives_[], size_t nx) {
    (void)derivatives_; (void)nx;
    return unsupported(c, "fmi2GetDerivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators; (void)ni;
    return unsupported(c, "fmi2GetEventIndicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    return unsupported(c, "fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal; (void)nx;
    return unsupported(c, "fmi2GetNominalsOfContinuousStates");
}

/* ------------------------------------------------------------------------------------------ */
/* co-simulation functions                                                                    */
/* ------------------------------------------------------------------------------------------ */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    if (nvr == 0 && c) return fmi2OK;
    return unsupported(c, "fmi2SetRealInputDerivatives"); /* canInterpolateInputs="false" */
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    if (nvr == 0 && c) return fmi2OK;
    return unsupported(c, "fmi2GetRealOutputDerivatives"); /* maxOutputDerivativeOrder="0" */
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    double x[N_STATES], delta, Fdist, hs;
    long n, k;
    int i;
    CHECK_INSTANCE(c, "fmi2DoStep")
    (void)noSetFMUStatePriorToCurrentPoint;
    if (m->mode != MODE_STEP_COMPLETE) return invalidState(m, "fmi2DoStep");
    if (!(communicationStepSize > 0.0) || !isfinite(communicationStepSize)) {
        logMsg(m, fmi2Error, "logStatusError",
               "fmi2DoStep: communication step size must be > 0, got %g.", communicationStepSize);
        return fmi2Error;
    }
    if (fabs(currentCommunicationPoint - m->time) > 1e-9 * (1.0 + fabs(m->time))) {
        logMsg(m, fmi2Warning, "logStatusWarning",
               "fmi2DoStep: communication point %.12g differs from FMU time %.12g.",
               currentCommunicationPoint, m->time);
    }

    if ((m->fault_kind == FAULT_STEP_DISCARD || m->fault_kind == FAULT_STEP_ERROR_SILENT) &&
        currentCommunicationPoint + communicationStepSize > m->fault_time) {
        m->mode = MODE_STEP_FAILED; /* the step is not taken: state and time stay at its start */
        if (m->fault_kind == FAULT_STEP_ERROR_SILENT) return fmi2Error; /* no message on purpose */
        logMsg(m, fmi2Discard, "logStatusError",
               "fmi2DoStep: tyre model left its valid range at t = %g s (injected fault).",
               currentCommunicationPoint + communicationStepSize);
        return fmi2Discard;
    }

    n = (long)ceil(communicationStepSize / MAX_SUBSTEP - 1e-9);
    if (n < 1) n = 1;
    hs = communicationStepSize / (double)n;
    delta = steerRad(m);
    Fdist = m->side_force;

    memcpy(x, m->x, sizeof(x));
    for (k = 0; k < n; k++) rk4(m, x, hs, delta, Fdist);

    for (i = 0; i < N_STATES; i++) {
        if (!isfinite(x[i])) {
            logMsg(m, fmi2Error, "logStatusError",
                   "fmi2DoStep: non-finite state at t = %g (inputs steer_deg = %g, side_force = %g).",
                   currentCommunicationPoint + communicationStepSize, m->steer_deg, m->side_force);
            m->mode = MODE_STEP_FAILED;
            return fmi2Error;
        }
    }
    memcpy(m->x, x, sizeof(x));
    m->time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep"); /* fmi2DoStep never returns fmi2Pending */
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    CHECK_INSTANCE(c, "fmi2GetStatus")
    (void)s;
    (void)value;
    return fmi2Discard; /* no asynchronous steps */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    CHECK_INSTANCE(c, "fmi2GetRealStatus")
    if (s == fmi2LastSuccessfulTime && value) {
        *value = m->time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    CHECK_INSTANCE(c, "fmi2GetIntegerStatus")
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    CHECK_INSTANCE(c, "fmi2GetBooleanStatus")
    if (s == fmi2Terminated && value) {
        *value = fmi2False; /* the slave never requests termination */
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    CHECK_INSTANCE(c, "fmi2GetStringStatus")
    (void)s;
    (void)value;
    return fmi2Discard;
}
