/* The FMU's binary: brings in the Python the FMU was built with, then forwards every FMI 2.0
 * call to pythonfmu's own binary (pythonfmu-export.so beside this file).
 *
 * Why (docs/importing.md):
 * - pythonfmu's binary needs a Python already loaded in the process (a C or C++ host fails with
 *   "undefined symbol: _Py_NoneStruct"); when no Python is there, this loader loads the build's
 *   libpython and starts it with the build's home and module search path, without signal handlers.
 *   A host that runs Python already (FMPy) keeps its own and nothing is loaded.
 * - pythonfmu 0.7's binary releases its interpreter holder twice at process exit (a C++ static
 *   destructor, then its library destructor assigns to the destroyed shared_ptr): a write into freed
 *   heap that glibc later reports as "free(): corrupted unsorted chunks". Releasing it once, from an
 *   exit handler registered after that destructor (so run before it), leaves both later calls
 *   with an empty pointer. The loader never finalises an interpreter it started: extension
 *   modules (numpy, scipy) are not safe to unload at exit.
 * - pythonfmu maps do_step returning False to fmi2Discard; our models return False only to refuse
 *   a step (with a logged message), which is fmi2Error.
 * - pythonfmu passes no message to the host's logger unless debug logging is on: a host would see
 *   "status 3" without the reason. Error and fatal messages always reach the logger.
 *
 * loader_config.h (written by build_fmus.py) defines NMS_LIBPYTHON, NMS_PYTHON_HOME and
 * NMS_PYTHON_PATH (NULL-terminated list of module search paths).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <dlfcn.h>
#include <libgen.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "loader_config.h"

#define REAL_LIBRARY "pythonfmu-export.so"

static const fmi2String ERROR_CATEGORIES[] = {"logStatusError", "logStatusFatal"};

/* every forwarded function, by its FMI type */
#define FMI2_FORWARDED(X) \
    X(fmi2SetDebugLogging) X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetupExperiment) \
    X(fmi2EnterInitializationMode) X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) \
    X(fmi2GetReal) X(fmi2GetInteger) X(fmi2GetBoolean) X(fmi2GetString) \
    X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2SetString) \
    X(fmi2GetFMUstate) X(fmi2SetFMUstate) X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) \
    X(fmi2SerializeFMUstate) X(fmi2DeSerializeFMUstate) X(fmi2GetDirectionalDerivative) \
    X(fmi2SetRealInputDerivatives) X(fmi2GetRealOutputDerivatives) X(fmi2DoStep) X(fmi2CancelStep) \
    X(fmi2GetStatus) X(fmi2GetRealStatus) X(fmi2GetIntegerStatus) X(fmi2GetBooleanStatus) \
    X(fmi2GetStringStatus)

static struct {
#define FIELD(name) name##TYPE *name;
    FMI2_FORWARDED(FIELD)
#undef FIELD
    void (*release_interpreter_holder)(void);
} real;

static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;
static int loaded = 0;
static char load_error[4096];

static void release_interpreter_holder(void) {
    if (real.release_interpreter_holder) real.release_interpreter_holder();
}

#define PYFN(name) __typeof__(&name) p_##name = (__typeof__(&name))dlsym(RTLD_DEFAULT, #name)

/* Start the build's Python unless the process has one running. */
static int ensure_python(void) {
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized") && !dlopen(NMS_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL)) {
        snprintf(load_error, sizeof load_error, "cannot load %s, the Python this FMU was built with (%s); "
                 "rebuild the FMU on this machine (cosim build)", NMS_LIBPYTHON, dlerror());
        return 0;
    }
    PYFN(Py_IsInitialized);
    if (p_Py_IsInitialized()) return 1;
    PYFN(PyConfig_InitPythonConfig);
    PYFN(PyConfig_SetBytesString);
    PYFN(PyWideStringList_Append);
    PYFN(Py_DecodeLocale);
    PYFN(PyMem_RawFree);
    PYFN(Py_InitializeFromConfig);
    PYFN(PyConfig_Clear);
    PYFN(PyStatus_Exception);
    PYFN(PyEval_SaveThread);
    PyConfig config;
    p_PyConfig_InitPythonConfig(&config);
    config.install_signal_handlers = 0;    /* the host's signals stay the host's */
    config.parse_argv = 0;
    config.site_import = 0;                /* the build's exact path below, site-packages included */
    PyStatus status = p_PyConfig_SetBytesString(&config, &config.home, NMS_PYTHON_HOME);
    config.module_search_paths_set = 1;
    for (const char *const *path = NMS_PYTHON_PATH; *path && !p_PyStatus_Exception(status); path++) {
        wchar_t *wide = p_Py_DecodeLocale(*path, NULL);
        status = p_PyWideStringList_Append(&config.module_search_paths, wide);
        p_PyMem_RawFree(wide);
    }
    if (!p_PyStatus_Exception(status)) status = p_Py_InitializeFromConfig(&config);
    p_PyConfig_Clear(&config);
    if (p_PyStatus_Exception(status)) {
        snprintf(load_error, sizeof load_error, "cannot start Python from %s: %s", NMS_PYTHON_HOME,
                 status.err_msg ? status.err_msg : "unknown error");
        return 0;
    }
    p_PyEval_SaveThread();                 /* pythonfmu takes the GIL per call, from any thread */
    return 1;
}

static int load_real(void) {
    Dl_info self;
    char path[4096];
    if (!dladdr((void *)&load_real, &self) || !self.dli_fname) {
        snprintf(load_error, sizeof load_error, "cannot locate the FMU binary");
        return 0;
    }
    snprintf(path, sizeof path, "%s", self.dli_fname);
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", dirname(path));
    snprintf(path, sizeof path, "%s/%s", dir, REAL_LIBRARY);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        snprintf(load_error, sizeof load_error, "cannot load %s: %s", path, dlerror());
        return 0;
    }
#define RESOLVE(name) \
    if (!(real.name = (name##TYPE *)dlsym(lib, #name))) { \
        snprintf(load_error, sizeof load_error, "%s lacks %s", path, #name); return 0; }
    FMI2_FORWARDED(RESOLVE)
#undef RESOLVE
    real.release_interpreter_holder = (void (*)(void))dlsym(lib, "finalizePythonInterpreter");
    atexit(release_interpreter_holder);    /* registered after pythonfmu's static destructor */
    return 1;
}

static int ensure_loaded(void) {
    pthread_mutex_lock(&load_lock);
    if (!loaded) loaded = ensure_python() && load_real();
    pthread_mutex_unlock(&load_lock);
    return loaded;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (!ensure_loaded()) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "%s", load_error);
        else
            fprintf(stderr, "%s: %s\n", instanceName ? instanceName : "FMU", load_error);
        return NULL;
    }
    fmi2Component c = real.fmi2Instantiate(instanceName, fmuType, guid, resourceLocation, functions, visible,
                                           loggingOn);
    if (c && !loggingOn) real.fmi2SetDebugLogging(c, fmi2True, 2, ERROR_CATEGORIES);
    return c;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    return on ? real.fmi2SetDebugLogging(c, on, n, categories) : real.fmi2SetDebugLogging(c, fmi2True, 2, ERROR_CATEGORIES);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    fmi2Status status = real.fmi2DoStep(c, t, h, no_set_prior);
    return status == fmi2Discard ? fmi2Error : status;
}

/* the rest pass through unchanged; no component exists before fmi2Instantiate has loaded them */
#define PASS(name, params, args) \
    fmi2Status name params { return real.name args; }

void fmi2FreeInstance(fmi2Component c) { real.fmi2FreeInstance(c); }
PASS(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real t0, fmi2Boolean stop_on,
                           fmi2Real t1), (c, tol_on, tol, t0, stop_on, t1))
PASS(fmi2EnterInitializationMode, (fmi2Component c), (c))
PASS(fmi2ExitInitializationMode, (fmi2Component c), (c))
PASS(fmi2Terminate, (fmi2Component c), (c))
PASS(fmi2Reset, (fmi2Component c), (c))
PASS(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (c, vr, n, v))
PASS(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]), (c, vr, n, v))
PASS(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]), (c, vr, n, v))
PASS(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]), (c, vr, n, v))
PASS(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]), (c, vr, n, v))
PASS(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]), (c, vr, n, v))
PASS(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]), (c, vr, n, v))
PASS(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]), (c, vr, n, v))
PASS(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))
PASS(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (c, s))
PASS(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))
PASS(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *size), (c, s, size))
PASS(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte bytes[], size_t size), (c, s, bytes, size))
PASS(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *s),
     (c, bytes, size, s))
PASS(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                    const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]),
     (c, u, nu, z, nz, dv, dz))
PASS(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                   const fmi2Integer order[], const fmi2Real v[]), (c, vr, n, order, v))
PASS(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                    const fmi2Integer order[], fmi2Real v[]), (c, vr, n, order, v))
PASS(fmi2CancelStep, (fmi2Component c), (c))
PASS(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (c, k, v))
PASS(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (c, k, v))
PASS(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (c, k, v))
PASS(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (c, k, v))
PASS(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (c, k, v))
