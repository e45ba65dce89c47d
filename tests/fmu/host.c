/* A minimal FMI 2.0 co-simulation master in C: a process with no Python in it that loads
 * an FMU's shared library with dlopen, as a Rust plant would, to find out (and test) what
 * a pythonfmu FMU needs from its host (tests/src/python.rs, python_env()).
 *
 *   host FMU_DIR MODEL_IDENTIFIER U [STEPS [H [r:VR=VALUE | i:VR=VALUE]...]]
 *
 * FMU_DIR is the unpacked FMU, an absolute path (modelDescription.xml, binaries/linux64/<id>.so,
 * resources/). The host instantiates the slave (GUID read from modelDescription.xml),
 * sets the Real (r:) and Integer (i:) start values given, initializes at t = 0, holds
 * the input u (value reference 0) at U and runs STEPS (default 100) steps of H s
 * (default 0.3), printing "<time after the step> <y>" per step, y being value
 * reference 1. The FMU's log messages go to stderr. Exit status 0 when every call
 * returned fmi2OK (or fmi2Warning), otherwise 1 after naming the call and its status.
 *
 * Build: gcc -O1 -Itests/fmu/include tests/fmu/host.c -o host -ldl
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static const char *status_name(fmi2Status s) {
    switch (s) {
    case fmi2OK: return "fmi2OK";
    case fmi2Warning: return "fmi2Warning";
    case fmi2Discard: return "fmi2Discard";
    case fmi2Error: return "fmi2Error";
    case fmi2Fatal: return "fmi2Fatal";
    case fmi2Pending: return "fmi2Pending";
    }
    return "unknown status";
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    char text[4096];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message ? message : "", ap);
    va_end(ap);
    fprintf(stderr, "[%s] %s %s: %s\n", instance ? instance : "?", status_name(status),
            category ? category : "", text);
}

static void *resolve(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "host: symbol %s is missing: %s\n", name, dlerror());
        exit(1);
    }
    return f;
}

static void check(const char *call, fmi2Status s) {
    if (s != fmi2OK && s != fmi2Warning) {
        fprintf(stderr, "host: %s returned %s\n", call, status_name(s));
        exit(1);
    }
}

/* The guid="..." attribute of the root element of modelDescription.xml. */
static char *read_guid(const char *dir) {
    char path[4096];
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    FILE *f = fopen(path, "rb");
    if (!f) {
        perror(path);
        exit(1);
    }
    static char xml[1 << 20];
    size_t n = fread(xml, 1, sizeof xml - 1, f);
    fclose(f);
    xml[n] = 0;
    char *g = strstr(xml, "guid=\"");
    if (!g) {
        fprintf(stderr, "host: no guid in %s\n", path);
        exit(1);
    }
    g += 6;
    char *end = strchr(g, '"');
    if (!end) {
        fprintf(stderr, "host: unterminated guid in %s\n", path);
        exit(1);
    }
    *end = 0;
    return g;
}

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: %s FMU_DIR MODEL_IDENTIFIER U [STEPS [H [r:VR=V | i:VR=V]...]]\n",
                argv[0]);
        return 2;
    }
    /* One line per step even into a pipe, so the steps before a crash are not lost. */
    setvbuf(stdout, NULL, _IOLBF, 0);
    const char *dir = argv[1], *id = argv[2];
    double u = atof(argv[3]);
    int steps = argc > 4 ? atoi(argv[4]) : 100;
    double h = argc > 5 ? atof(argv[5]) : 0.3;

    char so[4096], resources[4096];
    snprintf(so, sizeof so, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    void *lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "host: dlopen %s: %s\n", so, dlerror());
        return 1;
    }
    fmi2InstantiateTYPE *instantiate = resolve(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = resolve(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = resolve(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init = resolve(lib, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = resolve(lib, "fmi2SetReal");
    fmi2SetIntegerTYPE *set_integer = resolve(lib, "fmi2SetInteger");
    fmi2DoStepTYPE *do_step = resolve(lib, "fmi2DoStep");
    fmi2GetRealTYPE *get_real = resolve(lib, "fmi2GetReal");
    fmi2TerminateTYPE *terminate = resolve(lib, "fmi2Terminate");
    fmi2FreeInstanceTYPE *free_instance = resolve(lib, "fmi2FreeInstance");

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c =
        instantiate("host", fmi2CoSimulation, read_guid(dir), resources, &cb, fmi2False, fmi2True);
    if (!c) {
        fprintf(stderr, "host: fmi2Instantiate returned NULL\n");
        return 1;
    }
    for (int i = 6; i < argc; i++) {
        char kind = argv[i][0];
        fmi2ValueReference vr;
        double value;
        if ((kind != 'r' && kind != 'i') || argv[i][1] != ':' ||
            sscanf(argv[i] + 2, "%u=%lf", &vr, &value) != 2) {
            fprintf(stderr, "host: bad start value %s (r:VR=VALUE or i:VR=VALUE)\n", argv[i]);
            return 2;
        }
        if (kind == 'r') {
            check("fmi2SetReal", set_real(c, &vr, 1, &value));
        } else {
            fmi2Integer v = (fmi2Integer)value;
            check("fmi2SetInteger", set_integer(c, &vr, 1, &v));
        }
    }
    check("fmi2SetupExperiment", setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    check("fmi2EnterInitializationMode", enter(c));
    check("fmi2ExitInitializationMode", exit_init(c));
    const fmi2ValueReference vr_u = 0, vr_y = 1;
    for (int k = 0; k < steps; k++) {
        double t = k * h, y;
        check("fmi2SetReal", set_real(c, &vr_u, 1, &u));
        check("fmi2DoStep", do_step(c, t, h, fmi2True));
        check("fmi2GetReal", get_real(c, &vr_y, 1, &y));
        printf("%.17g %.17g\n", (k + 1) * h, y);
    }
    fflush(stdout);
    check("fmi2Terminate", terminate(c));
    free_instance(c);
    dlclose(lib);
    return 0;
}
