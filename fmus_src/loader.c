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
 * - Which Python (docs/importing.md, "Which Python an FMU uses"): (1) the build's, when its
 *   libpython, home and module search path are still there with numpy and pythonfmu on that path
 *   (checked with stat only: no process is started, as before); else (2) the one named by
 *   NMS_COSIM_PYTHON (an executable, or a prefix: a venv or installation folder) and (3)
 *   python3.MINOR, then python3, on PATH. For (2) and (3) the executable is run once
 *   (posix_spawn, stdin /dev/null, -E) with PROBE below: it prints its version, sys.base_prefix,
 *   its shared libpython (sysconfig LIBDIR + INSTSONAME/LDLIBRARY), its sys.path and whether numpy
 *   and pythonfmu import. A candidate is taken when it is Python MAJOR.MINOR of the headers this
 *   loader was compiled with (PyConfig's layout is per minor version), has numpy and pythonfmu
 *   and its libpython loads. Nothing is loaded before a candidate passed every other check, so
 *   no second libpython enters the process. When all fail, fmi2Instantiate logs each place tried
 *   and what was missing there, and names NMS_COSIM_PYTHON.
 *
 * - A standalone FMU (cosim build --standalone: NMS_STANDALONE defined) carries its Python in
 *   resources/python of the unpacked FMU, beside binaries/ (found from this file's own path):
 *   lib/NMS_BUNDLED_LIBPYTHON, the standard library as compiled modules in lib/NMS_BUNDLED_STDLIB,
 *   lib/NMS_BUNDLED_LIBDIR/lib-dynload and .../site-packages (numpy, pythonfmu). No other Python
 *   is looked for. In a process whose Python runs already (a Python host such as FMPy, or a
 *   standalone FMU loaded before this one: one process holds one interpreter) that Python is
 *   used when it is PY_MM, the bundle's site-packages appended to its sys.path (the host's own
 *   numpy and pythonfmu come first); another version is refused with one message.
 *
 * loader_config.h (written by build_fmus.py) defines NMS_LIBPYTHON, NMS_PYTHON_HOME,
 * NMS_PYTHON_PREFIX (the build's sys.prefix, for messages) and NMS_PYTHON_PATH (NULL-terminated
 * list of module search paths), or for a standalone FMU NMS_STANDALONE and the NMS_BUNDLED_* names.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <limits.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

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
static char load_error[8192];
static int broken = 0;                     /* a libpython was loaded but would not start: no retry */

static void release_interpreter_holder(void) {
    if (real.release_interpreter_holder) real.release_interpreter_holder();
}

#define PYFN(name) __typeof__(&name) p_##name = (__typeof__(&name))dlsym(RTLD_DEFAULT, #name)

/* ---- which Python: the build's, NMS_COSIM_PYTHON, PATH (see the top of this file) ---- */

#ifndef NMS_PYTHON_PREFIX
#define NMS_PYTHON_PREFIX NMS_PYTHON_HOME
#endif
#define STR_(x) #x
#define STR(x) STR_(x)
#define PY_MM STR(PY_MAJOR_VERSION) "." STR(PY_MINOR_VERSION)   /* "3.11": the headers' version */
#define PYTHON_ENV "NMS_COSIM_PYTHON"
#define MAX_PATHS 256
#define PROBE_SECONDS 60

extern char **environ;

typedef struct {
    char libpython[PATH_MAX], home[PATH_MAX], prefix[PATH_MAX], exe[PATH_MAX];
    const char *paths[MAX_PATHS + 1];    /* the module search path, NULL-terminated */
    char *output;                        /* the probe's output the paths point into (or NULL) */
} Python;

static Python chosen;
static char tried[6144];                 /* each place tried and what was missing there */
static char fallback[8192];              /* logged as a warning when not the build's Python runs */
static char seen[4][2 * PATH_MAX];       /* executables probed already (directory + real path) */
static int n_seen;

/* the probe a candidate executable runs: its version first; the rest only when it is PY_MM */
static const char PROBE[] =
    "import os, sys\n"
    "have = '%d.%d' % sys.version_info[:2]\n"
    "print('nms:version ' + have)\n"
    "if have == sys.argv[1]:\n"
    "    import sysconfig\n"
    "    v = sysconfig.get_config_var\n"
    "    print('nms:prefix ' + sys.prefix)\n"
    "    print('nms:home ' + sys.base_prefix)\n"
    "    libdir = v('LIBDIR') or ''\n"
    "    libs = [os.path.join(d, n) for d in (libdir, os.path.join(libdir, v('MULTIARCH') or ''))\n"
    "            for n in (v('INSTSONAME'), v('LDLIBRARY')) if n and '.so' in n]\n"
    "    for lib in [l for l in libs if os.path.isfile(l)][:1]:\n"
    "        print('nms:libpython ' + lib)\n"
    "    for p in sys.path:\n"
    "        if p and os.path.exists(p):\n"
    "            print('nms:path ' + os.path.abspath(p))\n"
    "    for m in ('numpy', 'pythonfmu'):\n"
    "        try:\n"
    "            __import__(m)\n"
    "        except Exception as e:\n"
    "            why = (str(e).splitlines() or [''])[0]\n"
    "            print('nms:missing %s not importable: %s' % (m, why if isinstance(e, ImportError) else type(e).__name__ + ': ' + why))\n";

static void note(const char *format, ...) {
    size_t n = strlen(tried);
    if (n + 1 >= sizeof tried) return;
    va_list args;
    va_start(args, format);
    vsnprintf(tried + n, sizeof tried - n, format, args);
    va_end(args);
}

static int is_file(const char *path) { struct stat st; return stat(path, &st) == 0 && S_ISREG(st.st_mode); }
static int is_dir(const char *path) { struct stat st; return stat(path, &st) == 0 && S_ISDIR(st.st_mode); }
static int exists(const char *path) { struct stat st; return stat(path, &st) == 0; }
static int is_exec(const char *path) { return is_file(path) && access(path, X_OK) == 0; }

/* a package directory (name/__init__.py) on the path: what the import system would find */
static int on_path(const char *const *paths, const char *name) {
    char file[PATH_MAX];
    for (; *paths; paths++) {
        snprintf(file, sizeof file, "%s/%s/__init__.py", *paths, name);
        if (is_file(file)) return 1;
        snprintf(file, sizeof file, "%s/%s/__init__.pyc", *paths, name);
        if (is_file(file)) return 1;
    }
    return 0;
}

static int stdlib_on_path(const char *const *paths) {
    if (on_path(paths, "encodings")) return 1;
    for (; *paths; paths++)
        if (is_file(*paths)) return 1;   /* a zip of the standard library (python311.zip) */
    return 0;
}

static int find_on_path(const char *name, char *out) {
    const char *path = getenv("PATH");
    while (path && *path) {
        const char *end = strchr(path, ':');
        size_t n = end ? (size_t)(end - path) : strlen(path);
        if (n > 0 && n < PATH_MAX) {     /* an empty entry (the current folder) is not searched */
            snprintf(out, PATH_MAX, "%.*s/%s", (int)n, path, name);
            if (is_exec(out)) return 1;
        }
        path = end ? end + 1 : NULL;
    }
    return 0;
}

/* 1 when exe was probed before (same folder, so the same pyvenv.cfg, and the same file) */
static int probed_before(const char *exe) {
    char key[2 * PATH_MAX], copy[PATH_MAX], resolved[PATH_MAX];
    snprintf(copy, sizeof copy, "%s", exe);
    if (!realpath(exe, resolved)) snprintf(resolved, sizeof resolved, "%s", exe);
    snprintf(key, sizeof key, "%s\n%s", dirname(copy), resolved);
    for (int i = 0; i < n_seen; i++)
        if (strcmp(seen[i], key) == 0) return 1;
    if (n_seen < 4) snprintf(seen[n_seen++], sizeof seen[0], "%s", key);
    return 0;
}

static int load_libpython(Python *py, int load) {
    if (load && !dlopen(py->libpython, RTLD_NOW | RTLD_GLOBAL)) {
        note(" (cannot load %s: %s)", py->libpython, dlerror());
        return 0;
    }
    return 1;
}

/* (1) the build's Python, checked without running anything */
static int try_build(Python *py, int load) {
    char why[4096] = "", *at = why;
    size_t left = sizeof why;
#define WHY(...) do { int k_ = snprintf(at, left, __VA_ARGS__); if (k_ > 0 && (size_t)k_ < left) { at += k_; left -= k_; } } while (0)
    int usable = 1, listed = 0;
    if (load && !is_file(NMS_LIBPYTHON)) { WHY("missing: %s", NMS_LIBPYTHON); listed = 1; usable = 0; }
    if (!is_dir(NMS_PYTHON_HOME)) { WHY("%s%s", listed ? ", " : "missing: ", NMS_PYTHON_HOME); listed = 1; usable = 0; }
    for (const char *const *path = NMS_PYTHON_PATH; *path; path++)
        if (!exists(*path)) { WHY("%s%s", listed ? ", " : "missing: ", *path); listed = 1; }
    int numpy = on_path(NMS_PYTHON_PATH, "numpy"), pythonfmu = on_path(NMS_PYTHON_PATH, "pythonfmu");
    if (!numpy || !pythonfmu) {
        WHY("%s%s%s%s not on its module search path", why[0] ? "; " : "", numpy ? "" : "numpy",
            numpy || pythonfmu ? "" : ", ", pythonfmu ? "" : "pythonfmu");
        usable = 0;
    }
    if (!stdlib_on_path(NMS_PYTHON_PATH)) { WHY("%sno standard library on its module search path", why[0] ? "; " : ""); usable = 0; }
#undef WHY
    note("the build's Python %s", NMS_PYTHON_PREFIX);
    if (!usable) { note(" (%s)", why); return 0; }
    snprintf(py->libpython, sizeof py->libpython, "%s", NMS_LIBPYTHON);
    snprintf(py->home, sizeof py->home, "%s", NMS_PYTHON_HOME);
    int n = 0;
    for (const char *const *path = NMS_PYTHON_PATH; *path && n < MAX_PATHS; path++) py->paths[n++] = *path;
    py->paths[n] = NULL;
    return load_libpython(py, load);
}

/* run exe with PROBE: its output (stdout and stderr), malloc'd, or NULL with the reason in why */
static char *run_probe(const char *exe, char *why, size_t why_size, int *status) {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) {
        snprintf(why, why_size, "cannot make a pipe (%s)", strerror(errno));
        return NULL;
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
    posix_spawn_file_actions_adddup2(&actions, fds[1], 2);
    char *argv[] = {(char *)exe, "-E", "-c", (char *)PROBE, PY_MM, NULL};
    pid_t pid;
    int err = posix_spawn(&pid, exe, &actions, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    if (err) {
        close(fds[0]);
        snprintf(why, why_size, "cannot run it (%s)", strerror(err));
        return NULL;
    }
    size_t cap = 1 << 16, len = 0;
    char *out = malloc(cap + 1), chunk[4096];
    time_t deadline = time(NULL) + PROBE_SECONDS;
    int timed_out = 0;
    for (;;) {
        long left = (long)(deadline - time(NULL));
        struct pollfd p = {fds[0], POLLIN, 0};
        int r = left > 0 ? poll(&p, 1, (int)(left * 1000)) : 0;
        if (r < 0 && errno == EINTR) continue;
        if (r == 0) { timed_out = 1; kill(pid, SIGKILL); break; }
        if (r < 0) break;
        ssize_t got = read(fds[0], chunk, sizeof chunk);
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0) break;
        size_t take = len + (size_t)got > cap ? cap - len : (size_t)got;
        if (out) memcpy(out + len, chunk, take);
        len += take;
    }
    close(fds[0]);
    *status = -1;
    int s;
    pid_t w;
    while ((w = waitpid(pid, &s, 0)) < 0 && errno == EINTR) {}
    if (w == pid) *status = WIFEXITED(s) ? WEXITSTATUS(s) : 128 + (WIFSIGNALED(s) ? WTERMSIG(s) : 0);
    if (!out) { snprintf(why, why_size, "out of memory"); return NULL; }
    out[len] = 0;
    if (timed_out) {
        free(out);
        snprintf(why, why_size, "no answer within %d s", PROBE_SECONDS);
        return NULL;
    }
    return out;
}

/* (2), (3): run exe once, take what it says; a note ": why not" when it is not usable */
static int try_probe(const char *exe, Python *py, int load) {
    char why[512];
    int status;
    char *out = run_probe(exe, why, sizeof why, &status);
    if (!out) { note(" (%s)", why); return 0; }
    const char *version = NULL, *home = NULL, *lib = NULL, *prefix = NULL, *other = NULL;
    char missing[1024] = "";
    int n = 0;
    for (char *line = out, *next; line && *line; line = next) {
        if ((next = strchr(line, '\n'))) *next++ = 0;
        if (strncmp(line, "nms:version ", 12) == 0) version = line + 12;
        else if (strncmp(line, "nms:prefix ", 11) == 0) prefix = line + 11;
        else if (strncmp(line, "nms:home ", 9) == 0) home = line + 9;
        else if (strncmp(line, "nms:libpython ", 14) == 0) lib = line + 14;
        else if (strncmp(line, "nms:path ", 9) == 0) { if (n < MAX_PATHS) py->paths[n++] = line + 9; }
        else if (strncmp(line, "nms:missing ", 12) == 0) {
            size_t m = strlen(missing);
            snprintf(missing + m, sizeof missing - m, "%s%s", m ? "; " : "", line + 12);
        } else if (*line) other = line;
    }
    py->paths[n] = NULL;
    int usable = 0;
    if (!version)
        note(" (did not run as Python: exit status %d%s%s)", status, other ? ", " : "", other ? other : "");
    else if (strcmp(version, PY_MM) != 0)
        note(" (Python %s, not %s)", version, PY_MM);
    else if (!home || !prefix)
        note(" (its probe failed: exit status %d%s%s)", status, other ? ", " : "", other ? other : "");
    else if (!lib || missing[0])
        note(" (%s%s%s)", lib ? "" : "no shared libpython: built without --enable-shared?",
             lib || !missing[0] ? "" : "; ", missing);
    else
        usable = 1;
    if (usable) {
        snprintf(py->libpython, sizeof py->libpython, "%s", lib);
        snprintf(py->home, sizeof py->home, "%s", home);
        snprintf(py->prefix, sizeof py->prefix, "%s", prefix);
        snprintf(py->exe, sizeof py->exe, "%s", exe);
        py->output = out;
        if (load_libpython(py, load)) return 1;
        py->output = NULL;
    }
    free(out);
    return 0;
}

/* (2) NMS_COSIM_PYTHON: an executable, a name on PATH, or a prefix with bin/python3.MINOR ... */
static int try_env(Python *py, int load) {
    const char *value = getenv(PYTHON_ENV);
    if (!value || !*value) { note("%s unset", PYTHON_ENV); return 0; }
    note("%s=%s", PYTHON_ENV, value);
    char exe[PATH_MAX] = "";
    if (is_dir(value)) {
        static const char *const names[] = {"python" PY_MM, "python3", "python"};
        for (int i = 0; i < 3 && !exe[0]; i++) {
            snprintf(exe, sizeof exe, "%s/bin/%s", value, names[i]);
            if (!is_exec(exe)) exe[0] = 0;
        }
        if (!exe[0]) { note(" (no bin/python%s, bin/python3 or bin/python in it)", PY_MM); return 0; }
        note(": %s", exe);
    } else if (strchr(value, '/')) {
        if (!is_exec(value)) { note(" (%s)", exists(value) ? "not an executable" : "not found"); return 0; }
        snprintf(exe, sizeof exe, "%s", value);
    } else if (!find_on_path(value, exe)) {
        note(" (not found on PATH)");
        return 0;
    } else {
        note(": %s", exe);
    }
    probed_before(exe);
    return try_probe(exe, py, load);
}

/* (3) python3.MINOR, then python3, on PATH */
static int try_path(Python *py, int load) {
    static const char *const names[] = {"python" PY_MM, "python3"};
    const char *path = getenv("PATH");
    for (int i = 0; i < 2; i++) {
        char exe[PATH_MAX];
        if (i == 0) note("%s on PATH (%s)", names[i], path ? path : "unset");
        else note("; %s on PATH", names[i]);
        if (!find_on_path(names[i], exe)) { note(": not found"); continue; }
        note(": %s", exe);
        if (probed_before(exe)) { note(" (the same Python as above)"); continue; }
        if (try_probe(exe, py, load)) return 1;
    }
    return 0;
}

#ifdef NMS_STANDALONE
static char bundle[PATH_MAX];            /* resources/python of this FMU */
static char bundle_paths[3][PATH_MAX];

/* resources/python of the unpacked FMU: <fmu>/binaries/linux64/<this>.so -> <fmu>/resources/python */
static int locate_bundle(void) {
    Dl_info self;
    char path[PATH_MAX];
    if (!dladdr((void *)&locate_bundle, &self) || !self.dli_fname || !realpath(self.dli_fname, path)) return 0;
    char *binaries = dirname(dirname(path));     /* <fmu>/binaries */
    snprintf(bundle, sizeof bundle, "%.*s/resources/python", (int)(sizeof bundle - 24), dirname(binaries));
    return 1;
}

/* the FMU's own Python, checked with stat only */
static int try_bundled(Python *py, int load) {
    if (!locate_bundle()) { note("this FMU's own Python (cannot locate the FMU binary)"); return 0; }
    snprintf(py->libpython, sizeof py->libpython, "%s/lib/%s", bundle, NMS_BUNDLED_LIBPYTHON);
    snprintf(py->home, sizeof py->home, "%s", bundle);
    snprintf(py->prefix, sizeof py->prefix, "%s", bundle);
    snprintf(bundle_paths[0], PATH_MAX, "%s/lib/%s", bundle, NMS_BUNDLED_STDLIB);
    snprintf(bundle_paths[1], PATH_MAX, "%s/lib/%s/lib-dynload", bundle, NMS_BUNDLED_LIBDIR);
    snprintf(bundle_paths[2], PATH_MAX, "%s/lib/%s/site-packages", bundle, NMS_BUNDLED_LIBDIR);
    for (int i = 0; i < 3; i++) py->paths[i] = bundle_paths[i];
    py->paths[3] = NULL;
    note("this FMU's own Python %s", bundle);
    const char *missing = load && !is_file(py->libpython) ? py->libpython
        : !is_file(bundle_paths[0]) ? bundle_paths[0] : !is_dir(bundle_paths[1]) ? bundle_paths[1]
        : !on_path(py->paths, "numpy") ? "numpy in site-packages" : !on_path(py->paths, "pythonfmu")
        ? "pythonfmu in site-packages" : NULL;
    if (missing) { note(" (missing: %s; the FMU was unpacked incompletely)", missing); return 0; }
    return load_libpython(py, load);
}

/* A Python running in the process already: used when it is PY_MM, with the bundle's site-packages
 * after its own path; else refused (one interpreter per process). */
static int use_running_python(void) {
    PYFN(Py_GetVersion);
    const char *version = p_Py_GetVersion ? p_Py_GetVersion() : "?";
    size_t n = strlen(PY_MM);
    if (strncmp(version, PY_MM, n) != 0 || (version[n] >= '0' && version[n] <= '9')) {
        snprintf(load_error, sizeof load_error, "this standalone FMU carries Python %s (with numpy), but the host "
                 "process runs Python %.*s, and one process holds one Python: run it in a host without Python "
                 "(a C or C++ tool, libcosim) or in a Python %s host (e.g. FMPy on Python %s)",
                 PY_MM, (int)strcspn(version, " "), version, PY_MM, PY_MM);
        return 0;
    }
    if (!locate_bundle()) return 1;      /* the host's own packages, then */
    PYFN(PyGILState_Ensure);
    PYFN(PyGILState_Release);
    PYFN(PySys_GetObject);
    PYFN(PyUnicode_DecodeFSDefault);
    PYFN(PyList_Append);
    PYFN(PyErr_Clear);
    char site[PATH_MAX];
    snprintf(site, sizeof site, "%s/lib/%s/site-packages", bundle, NMS_BUNDLED_LIBDIR);
    PyGILState_STATE gil = p_PyGILState_Ensure();
    PyObject *path = p_PySys_GetObject("path"), *entry = p_PyUnicode_DecodeFSDefault(site);
    if (!path || !entry || p_PyList_Append(path, entry) != 0) p_PyErr_Clear();
    if (entry) { PYFN(Py_DecRef); p_Py_DecRef(entry); }
    p_PyGILState_Release(gil);
    return 1;
}
#endif

/* the first usable candidate in py (its libpython loaded when load), or 0 with load_error set */
static int find_python(Python *py, int load) {
    memset(py, 0, sizeof *py);
    tried[0] = fallback[0] = 0;
    n_seen = 0;
#ifdef NMS_STANDALONE
    if (try_bundled(py, load)) return 1;
    snprintf(load_error, sizeof load_error, "cannot start the Python of this standalone FMU. Tried: %s", tried);
    return 0;
#endif
    if (try_build(py, load)) return 1;
    char build_note[sizeof tried];
    snprintf(build_note, sizeof build_note, "%s", tried);
    note("; ");
    int found = try_env(py, load) ? 1 : (note("; "), try_path(py, load) ? 2 : 0);
    if (found) {
        snprintf(fallback, sizeof fallback, "%.4000s is not usable here; running %.1500s (Python %s, prefix %.1500s) instead, found by %s",
                 build_note, py->exe, PY_MM, py->prefix, found == 1 ? PYTHON_ENV : "PATH");
        return 1;
    }
    snprintf(load_error, sizeof load_error,
             "no usable Python %s with numpy and pythonfmu for this FMU. Tried: %s. Set %s to a Python %s "
             "executable (e.g. /path/venv/bin/python) or prefix (a venv or installation folder) with numpy "
             "and pythonfmu", PY_MM, tried, PYTHON_ENV, PY_MM);
    return 0;
}

/* Start a Python unless the process has one running: the host's is used as it is. */
static int ensure_python(void) {
    if (broken) return 0;
    int (*is_initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
#ifdef NMS_STANDALONE
    if (is_initialized && is_initialized()) return use_running_python();
#else
    if (is_initialized && is_initialized()) return 1;
#endif
    if (is_initialized) {                  /* a libpython in the process, not started: it is started */
        PYFN(Py_GetVersion);
        const char *version = p_Py_GetVersion ? p_Py_GetVersion() : "?";
        size_t n = strlen(PY_MM);
        if (strncmp(version, PY_MM, n) != 0 || (version[n] >= '0' && version[n] <= '9')) {
            snprintf(load_error, sizeof load_error, "the process has Python %.16s loaded (not started); this "
                     "FMU needs Python %s", version, PY_MM);
            return 0;
        }
    }
    Python *py = &chosen;
    if (!find_python(py, !is_initialized)) return 0;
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
    config.site_import = 0;                /* the exact path below, site-packages included */
    PyStatus status = p_PyConfig_SetBytesString(&config, &config.home, py->home);
    config.module_search_paths_set = 1;
    for (const char *const *path = py->paths; *path && !p_PyStatus_Exception(status); path++) {
        wchar_t *wide = p_Py_DecodeLocale(*path, NULL);
        status = p_PyWideStringList_Append(&config.module_search_paths, wide);
        p_PyMem_RawFree(wide);
    }
    if (!p_PyStatus_Exception(status)) status = p_Py_InitializeFromConfig(&config);
    p_PyConfig_Clear(&config);
    free(py->output);                      /* the config copied the strings */
    py->output = NULL;
    if (p_PyStatus_Exception(status)) {
        snprintf(load_error, sizeof load_error, "cannot start Python from %s: %s", py->home,
                 status.err_msg ? status.err_msg : "unknown error");
        broken = 1;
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

/* 1 when pythonfmu's binary is ready; message: the reason when not, else the warning to log once
 * when a Python other than the build's was started (else empty) */
static int ensure_loaded(char *message, size_t size) {
    pthread_mutex_lock(&load_lock);
    if (!loaded) loaded = ensure_python() && load_real();
    snprintf(message, size, "%s", loaded ? fallback : load_error);
    if (loaded) fallback[0] = 0;
    pthread_mutex_unlock(&load_lock);
    return loaded;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    char message[sizeof load_error];
    int ready = ensure_loaded(message, sizeof message);
    if (message[0]) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, ready ? fmi2Warning : fmi2Error,
                              ready ? "logStatusWarning" : "logStatusError", "%s", message);
        else
            fprintf(stderr, "%s: %s\n", instanceName ? instanceName : "FMU", message);
    }
    if (!ready) return NULL;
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
