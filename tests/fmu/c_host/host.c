/* A minimal FMI 2.0 co-simulation host, as a C tool would be: dlopen each FMU's binary,
 * instantiate, initialise, step them side by side, read one Real, terminate, free, exit.
 *
 *   host STEPS H MODE DIR ID GUID OUT IN AMPLITUDE [DIR ID GUID OUT IN AMPLITUDE ...]
 *
 * DIR is an extracted FMU, ID its model identifier, OUT the value reference of the Real printed
 * at the end, IN that of a Real input set to AMPLITUDE * sin(2 pi t) before every step. MODE "plain" steps STEPS times. MODE "state" steps STEPS/2, takes the FMU state
 * and its serialisation, steps to STEPS (first pass), restores the state, steps to STEPS again
 * (second pass), then deserialises into a fresh instance and steps it to STEPS (third pass);
 * it prints the three values per FMU, which must agree bit for bit. MODE "threads" steps each
 * FMU in a thread of its own (instantiated in the main thread, as hosts with worker pools do).
 * Output lines: "ID value [value value]" with %.17g; on stderr the time of the first FMU's
 * load + instantiate + initialise (which starts Python). Exit 0 on success, 1 on a failed call.
 * The environment variable HOST_START="ID:VR=VALUE[,ID:VR=VALUE...]" sets Real start values of
 * the FMU ID (fmi2SetReal after fmi2SetupExperiment, before fmi2EnterInitializationMode).
 */
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name ? name : "", (int)status, category ? category : "");
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

typedef struct {
    const char *id, *guid;
    char resources[4096];
    fmi2ValueReference vr, input;
    double amplitude;
    void *lib;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *do_step;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *state_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Fmu;

static void *symbol(Fmu *f, const char *name) {
    void *p = dlsym(f->lib, name);
    if (!p) { fprintf(stderr, "%s: missing %s\n", f->id, name); exit(1); }
    return p;
}

static void check(fmi2Status status, const Fmu *f, const char *what) {
    if (status > fmi2Warning) { fprintf(stderr, "%s: %s returned %d\n", f->id, what, (int)status); exit(1); }
}

static void load(Fmu *f, const char *dir) {
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, f->id);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) { fprintf(stderr, "%s: dlopen failed: %s\n", f->id, dlerror()); exit(1); }
    snprintf(f->resources, sizeof f->resources, "file://%s/resources", dir);
    f->instantiate = symbol(f, "fmi2Instantiate");
    f->setup = symbol(f, "fmi2SetupExperiment");
    f->enter_init = symbol(f, "fmi2EnterInitializationMode");
    f->exit_init = symbol(f, "fmi2ExitInitializationMode");
    f->do_step = symbol(f, "fmi2DoStep");
    f->get_real = symbol(f, "fmi2GetReal");
    f->set_real = symbol(f, "fmi2SetReal");
    f->get_state = symbol(f, "fmi2GetFMUstate");
    f->set_state = symbol(f, "fmi2SetFMUstate");
    f->free_state = symbol(f, "fmi2FreeFMUstate");
    f->state_size = symbol(f, "fmi2SerializedFMUstateSize");
    f->serialize = symbol(f, "fmi2SerializeFMUstate");
    f->deserialize = symbol(f, "fmi2DeSerializeFMUstate");
    f->terminate = symbol(f, "fmi2Terminate");
    f->free_instance = symbol(f, "fmi2FreeInstance");
}

static void set_starts(Fmu *f, fmi2Component c) {
    const char *spec = getenv("HOST_START");
    if (!spec) return;
    char *copy = strdup(spec), *save = NULL;
    size_t n = strlen(f->id);
    for (char *item = strtok_r(copy, ",", &save); item; item = strtok_r(NULL, ",", &save)) {
        unsigned vr;
        double value;
        if (strncmp(item, f->id, n) != 0 || item[n] != ':') continue;
        if (sscanf(item + n + 1, "%u=%lf", &vr, &value) != 2) {
            fprintf(stderr, "HOST_START: cannot read '%s' (ID:VR=VALUE)\n", item);
            exit(2);
        }
        fmi2ValueReference r = vr;
        fmi2Real x = value;
        check(f->set_real(c, &r, 1, &x), f, "fmi2SetReal of a start value");
    }
    free(copy);
}

static fmi2Component start(Fmu *f) {
    fmi2Component c = f->instantiate(f->id, fmi2CoSimulation, f->guid, f->resources, &callbacks,
                                     fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "%s: fmi2Instantiate failed\n", f->id); exit(1); }
    check(f->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), f, "fmi2SetupExperiment");
    set_starts(f, c);
    check(f->enter_init(c), f, "fmi2EnterInitializationMode");
    check(f->exit_init(c), f, "fmi2ExitInitializationMode");
    return c;
}

static void advance(Fmu *f, fmi2Component c, int from, int to, double h) {
    for (int k = from; k < to; k++) {
        fmi2Real u = f->amplitude * sin(2.0 * M_PI * k * h);
        check(f->set_real(c, &f->input, 1, &u), f, "fmi2SetReal");
        check(f->do_step(c, k * h, h, fmi2True), f, "fmi2DoStep");
    }
}

static double value(Fmu *f, fmi2Component c) {
    fmi2Real v;
    check(f->get_real(c, &f->vr, 1, &v), f, "fmi2GetReal");
    return v;
}

static void stop(Fmu *f, fmi2Component c) {
    check(f->terminate(c), f, "fmi2Terminate");
    f->free_instance(c);
}

typedef struct {
    Fmu *f;
    fmi2Component c;
    int steps;
    double h;
} Job;

static void *run_job(void *arg) {
    Job *job = arg;
    advance(job->f, job->c, 0, job->steps, job->h);
    return NULL;
}

int main(int argc, char **argv) {
    if (argc < 10 || (argc - 4) % 6 != 0) {
        fprintf(stderr, "usage: host STEPS H plain|state|threads DIR ID GUID OUT IN AMPLITUDE [...]\n");
        return 2;
    }
    int steps = atoi(argv[1]), n = (argc - 4) / 6;
    double h = atof(argv[2]);
    int state_mode = strcmp(argv[3], "state") == 0, thread_mode = strcmp(argv[3], "threads") == 0;
    Fmu *fmus = calloc(n, sizeof(Fmu));
    fmi2Component *comps = calloc(n, sizeof(fmi2Component));
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int i = 0; i < n; i++) {
        char **a = argv + 4 + 6 * i;
        fmus[i].id = a[1];
        fmus[i].guid = a[2];
        fmus[i].vr = (fmi2ValueReference)atoi(a[3]);
        fmus[i].input = (fmi2ValueReference)atoi(a[4]);
        fmus[i].amplitude = atof(a[5]);
        load(&fmus[i], a[0]);
        comps[i] = start(&fmus[i]);
        if (i == 0) {
            clock_gettime(CLOCK_MONOTONIC, &t1);
            fprintf(stderr, "first instantiate: %.3f s\n", (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec));
        }
    }
    if (thread_mode) {
        pthread_t *threads = calloc(n, sizeof(pthread_t));
        Job *jobs = calloc(n, sizeof(Job));
        for (int i = 0; i < n; i++) {
            jobs[i] = (Job){&fmus[i], comps[i], steps, h};
            pthread_create(&threads[i], NULL, run_job, &jobs[i]);
        }
        for (int i = 0; i < n; i++) pthread_join(threads[i], NULL);
        for (int i = 0; i < n; i++) printf("%s %.17g\n", fmus[i].id, value(&fmus[i], comps[i]));
        free(threads);
        free(jobs);
    }
    for (int i = 0; i < n && !thread_mode; i++) {
        Fmu *f = &fmus[i];
        if (!state_mode) {
            advance(f, comps[i], 0, steps, h);
            printf("%s %.17g\n", f->id, value(f, comps[i]));
            continue;
        }
        int half = steps / 2;
        advance(f, comps[i], 0, half, h);
        fmi2FMUstate s = NULL;
        check(f->get_state(comps[i], &s), f, "fmi2GetFMUstate");
        size_t size = 0;
        check(f->state_size(comps[i], s, &size), f, "fmi2SerializedFMUstateSize");
        fmi2Byte *bytes = malloc(size);
        check(f->serialize(comps[i], s, bytes, size), f, "fmi2SerializeFMUstate");
        advance(f, comps[i], half, steps, h);
        double first = value(f, comps[i]);
        check(f->set_state(comps[i], s), f, "fmi2SetFMUstate");
        advance(f, comps[i], half, steps, h);
        double second = value(f, comps[i]);
        check(f->free_state(comps[i], &s), f, "fmi2FreeFMUstate");
        fmi2Component fresh = start(f);
        fmi2FMUstate d = NULL;
        check(f->deserialize(fresh, bytes, size, &d), f, "fmi2DeSerializeFMUstate");
        check(f->set_state(fresh, d), f, "fmi2SetFMUstate");
        check(f->free_state(fresh, &d), f, "fmi2FreeFMUstate");
        advance(f, fresh, half, steps, h);
        double third = value(f, fresh);
        stop(f, fresh);
        free(bytes);
        printf("%s %.17g %.17g %.17g\n", f->id, first, second, third);
    }
    for (int i = 0; i < n; i++) stop(&fmus[i], comps[i]);
    free(comps);
    free(fmus);
    return 0;
}
