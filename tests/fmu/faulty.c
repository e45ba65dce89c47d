/* faulty: an FMI 2.0 co-simulation FMU that misbehaves on request, for testing how a
 * master (the hil plant) copes with a broken FMU. Its model description is
 * tests/fmu/faulty.modelDescription.xml (modelIdentifier "faulty").
 *
 * Variables (value reference: name, type, causality):
 *   0   u            Real     input      the lag's input
 *   1   y            Real     output     the lag's state and output, y(0) = 0
 *   100 mode         Integer  parameter  the behaviour, below (start FAULTY_MODE_START)
 *   101 fault_time   Real     parameter  when the fault strikes [s] (start 1)
 *   102 slow_factor  Real     parameter  scale of mode 7's sleep (start 1)
 *
 * Every mode integrates the first-order lag y' = -y + u exactly for an input held over
 * the step, y += (u - y) * (1 - exp(-h)), until the fault. The fault strikes in the
 * first fmi2DoStep whose currentCommunicationPoint t is at or after fault_time
 * (t >= fault_time - 1e-9 h, so t = 5 * 0.3 computed as 1.4999999999999998 counts as
 * 1.5):
 *   0  normal: no fault
 *   1  logs "tank ruptured" (fmi2Error, category logStatusError), returns fmi2Error;
 *      every later step too
 *   2  logs "step discarded", returns fmi2Discard (fmi2GetBooleanStatus(fmi2Terminated)
 *      is then fmi2True, fmi2GetRealStatus(fmi2LastSuccessfulTime) the step's start)
 *   3  logs "fatal fault", returns fmi2Fatal; every later fmi2DoStep, fmi2Terminate
 *      and fmi2Reset return fmi2Fatal
 *   4  logs "segfault now", then writes through a NULL pointer (SIGSEGV) inside fmi2DoStep
 *   5  hangs forever (pause() in a loop) inside fmi2DoStep
 *   6  fmi2Instantiate logs why and returns NULL. The mode is a parameter, set only after
 *      instantiation, so this mode takes effect through the compiled-in start value:
 *      build with -DFAULTY_MODE_START=6 (tests/src/fmu_fixtures.rs,
 *      faulty_fmu_with_mode); set with fmi2SetInteger, 6 behaves as 0
 *   7  a too-slow step: each fmi2DoStep after the fault sleeps 2 h * slow_factor
 *      seconds of wall clock, then steps normally
 * Any other mode: fmi2ExitInitializationMode logs it and returns fmi2Error.
 *
 * With -DFAULTY_NO_DOSTEP the library lacks fmi2DoStep (a missing-symbol fixture).
 *
 * Build: gcc -shared -fPIC -O1 -Itests/fmu/include tests/fmu/faulty.c -o faulty.so -lm
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "fmi2Functions.h"

#ifndef FAULTY_MODE_START
#define FAULTY_MODE_START 0
#endif

/* Must equal the guid of faulty.modelDescription.xml. */
#define FAULTY_GUID "{4c1d2a6e-9b0f-4e53-8a77-faa17f0c0de5}"

enum { VR_U = 0, VR_Y = 1, VR_MODE = 100, VR_FAULT_TIME = 101, VR_SLOW_FACTOR = 102 };

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    int logging;
    double u, y, fault_time, slow_factor;
    int mode;
    int failed;     /* mode 1 or 3 struck: every later step fails */
    int terminated; /* mode 2 struck: fmi2Terminated */
    double last_successful_time;
} Faulty;

static void say(Faulty *f, fmi2Status status, const char *category, const char *fmt, ...) {
    if (!f->cb.logger) return;
    char text[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    /* The text goes in as an argument, never as the format: it may hold a '%'. */
    f->cb.logger(f->cb.componentEnvironment, f->name, status, category, "%s", text);
}

/* ---- common functions ---------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n,
                               const fmi2String categories[]) {
    (void)n;
    (void)categories;
    ((Faulty *)c)->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)resourceLocation;
    (void)visible;
    Faulty probe = {0};
    if (functions) probe.cb = *functions;
    probe.name = (char *)(instanceName ? instanceName : "faulty");
    if (fmuType != fmi2CoSimulation) {
        say(&probe, fmi2Error, "logStatusError", "faulty is a co-simulation FMU only");
        return NULL;
    }
    if (!guid || strcmp(guid, FAULTY_GUID) != 0) {
        say(&probe, fmi2Error, "logStatusError", "wrong GUID %s, expected %s",
            guid ? guid : "(null)", FAULTY_GUID);
        return NULL;
    }
    if (FAULTY_MODE_START == 6) {
        say(&probe, fmi2Error, "logStatusError",
            "mode 6: fmi2Instantiate fails on purpose (returns NULL)");
        return NULL;
    }
    Faulty *f = calloc(1, sizeof *f);
    if (!f) return NULL;
    f->cb = probe.cb;
    f->name = strdup(probe.name);
    f->logging = loggingOn;
    f->mode = FAULTY_MODE_START;
    f->fault_time = 1.0;
    f->slow_factor = 1.0;
    return f;
}

void fmi2FreeInstance(fmi2Component c) {
    Faulty *f = c;
    if (!f) return;
    free(f->name);
    free(f);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    ((Faulty *)c)->last_successful_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Faulty *f = c;
    if (f->mode < 0 || f->mode > 7) {
        say(f, fmi2Error, "logStatusError", "unknown mode %d (0..=7)", f->mode);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Faulty *f = c;
    return f->mode == 3 && f->failed ? fmi2Fatal : fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Faulty *f = c;
    if (f->mode == 3 && f->failed) return fmi2Fatal;
    f->u = f->y = 0.0;
    f->mode = FAULTY_MODE_START;
    f->fault_time = 1.0;
    f->slow_factor = 1.0;
    f->failed = f->terminated = 0;
    f->last_successful_time = 0.0;
    return fmi2OK;
}

/* ---- getters and setters ------------------------------------------------------------- */

static fmi2Status unknown(Faulty *f, const char *what, fmi2ValueReference vr) {
    say(f, fmi2Error, "logStatusError", "%s: no variable with value reference %u", what, vr);
    return fmi2Error;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Faulty *f = c;
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_U: value[i] = f->u; break;
        case VR_Y: value[i] = f->y; break;
        case VR_FAULT_TIME: value[i] = f->fault_time; break;
        case VR_SLOW_FACTOR: value[i] = f->slow_factor; break;
        default: return unknown(f, "fmi2GetReal", vr[i]);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    Faulty *f = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_MODE) return unknown(f, "fmi2GetInteger", vr[i]);
        value[i] = f->mode;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)value;
    return nvr ? unknown(c, "fmi2GetBoolean", vr[0]) : fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)value;
    return nvr ? unknown(c, "fmi2GetString", vr[0]) : fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Faulty *f = c;
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_U: f->u = value[i]; break;
        case VR_FAULT_TIME: f->fault_time = value[i]; break;
        case VR_SLOW_FACTOR: f->slow_factor = value[i]; break;
        default: return unknown(f, "fmi2SetReal", vr[i]);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    Faulty *f = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_MODE) return unknown(f, "fmi2SetInteger", vr[i]);
        f->mode = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)value;
    return nvr ? unknown(c, "fmi2SetBoolean", vr[0]) : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)value;
    return nvr ? unknown(c, "fmi2SetString", vr[0]) : fmi2OK;
}

/* ---- not supported (canGetAndSetFMUstate, providesDirectionalDerivative false) -------- */

static fmi2Status unsupported(fmi2Component c, const char *what) {
    say(c, fmi2Error, "logStatusError", "%s is not supported", what);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return unsupported(c, "fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return unsupported(c, "fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return unsupported(c, "fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s;
    (void)n;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s;
    (void)b;
    (void)n;
    return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) {
    (void)b;
    (void)n;
    (void)s;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vu[],
                                        size_t nu, const fmi2ValueReference vk[], size_t nk,
                                        const fmi2Real dvk[], fmi2Real dvu[]) {
    (void)vu;
    (void)nu;
    (void)vk;
    (void)nk;
    (void)dvk;
    (void)dvu;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* ---- co-simulation ------------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

#ifndef FAULTY_NO_DOSTEP
static void sleep_seconds(double s) {
    if (!(s > 0.0)) return;
    struct timespec ts = {(time_t)s, (long)((s - floor(s)) * 1e9)};
    while (nanosleep(&ts, &ts) != 0) {
    }
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Faulty *f = c;
    if (f->failed) return f->mode == 3 ? fmi2Fatal : fmi2Error;
    if (f->terminated) {
        say(f, fmi2Error, "logStatusError", "fmi2DoStep after the simulation terminated");
        return fmi2Error;
    }
    if (t >= f->fault_time - 1e-9 * h) {
        switch (f->mode) {
        case 1:
            say(f, fmi2Error, "logStatusError", "tank ruptured");
            f->failed = 1;
            return fmi2Error;
        case 2:
            say(f, fmi2Discard, "logStatusDiscard", "step discarded");
            f->terminated = 1;
            f->last_successful_time = t;
            return fmi2Discard;
        case 3:
            say(f, fmi2Fatal, "logStatusFatal", "fatal fault");
            f->failed = 1;
            return fmi2Fatal;
        case 4:
            say(f, fmi2Error, "logStatusError", "segfault now");
            /* A real invalid access, not raise(SIGSEGV): a Rust host's stack-overflow
             * handler returns from a raised SIGSEGV (no faulting address) and the process
             * would go on. */
            *(volatile int *)0 = 1;
            break;
        case 5:
            for (;;) pause();
        case 7:
            sleep_seconds(2.0 * h * f->slow_factor);
            break;
        default:
            break;
        }
    }
    f->y += (f->u - f->y) * (1.0 - exp(-h));
    f->last_successful_time = t + h;
    return fmi2OK;
}
#endif

fmi2Status fmi2CancelStep(fmi2Component c) {
    (void)c;
    return fmi2OK;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)c;
    (void)s;
    *value = fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Faulty *f = c;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = f->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s,
                                fmi2Integer *value) {
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s,
                                fmi2Boolean *value) {
    Faulty *f = c;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = f->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}
