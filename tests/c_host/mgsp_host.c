/* A minimal FMI 2.0 co-simulation master in C, for the tests.
 *
 * usage: mgsp_host LIBRARY RESOURCE_URI GUID VR_X,VR_V,VR_A VR_OUT STEP N AMPLITUDE FREQUENCY
 *                  [r:VR=VALUE | i:VR=VALUE ...]
 * Loads the FMU's shared library, sets the given real (r:) and integer (i:) parameters in
 * initialisation mode, drives one base axis (its displacement, velocity and acceleration
 * inputs VR_X, VR_V, VR_A) with x = A sin(2 pi f t) for N steps of STEP seconds and prints
 * "t,y" of output VR_OUT after each step.
 * A NaN input at step N/2 checks that doStep refuses it (discard or error) and the host
 * goes on: the step is then repeated with the finite input.
 *
 * The host ends with _exit(): pythonfmu finalises the embedded Python at process exit from a
 * worker thread, after the static destructors of llvmlite (loaded by numba) have run, which
 * corrupts the heap (reproduced with a ten-line pythonfmu slave that compiles one numba
 * function). Everything the FMU computed has been delivered by then.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s|%d|%s] ", name, (int)status, category);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

#define LOAD(name)                                                              \
    name##TYPE *name = (name##TYPE *)dlsym(lib, #name);                         \
    if (!name) { fprintf(stderr, "missing %s\n", #name); return 2; }

int main(int argc, char **argv) {
    if (argc < 10) {
        fprintf(stderr, "usage: %s LIB URI GUID VR_IN VR_OUT STEP N A F [r:VR=VALUE|i:VR=VALUE ...]\n",
                argv[0]);
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    LOAD(fmi2Instantiate) LOAD(fmi2SetupExperiment) LOAD(fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationMode) LOAD(fmi2SetReal) LOAD(fmi2GetReal) LOAD(fmi2DoStep)
    LOAD(fmi2SetInteger)
    LOAD(fmi2Terminate) LOAD(fmi2FreeInstance)
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference vr_in[3];
    if (sscanf(argv[4], "%u,%u,%u", &vr_in[0], &vr_in[1], &vr_in[2]) != 3) return 2;
    fmi2ValueReference vr_out = (fmi2ValueReference)atoi(argv[5]);
    double h = atof(argv[6]), amp = atof(argv[8]), f = atof(argv[9]);
    int n = atoi(argv[7]);
    fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, argv[3], argv[2], &cb, fmi2False, fmi2True);
    if (!c) { fprintf(stderr, "instantiate failed\n"); return 1; }
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning) return 1;
    if (fmi2EnterInitializationMode(c) > fmi2Warning) return 1;
    for (int i = 10; i < argc; i++) {
        char kind;
        fmi2ValueReference vr;
        double value;
        if (sscanf(argv[i], "%c:%u=%lf", &kind, &vr, &value) != 3 || (kind != 'r' && kind != 'i')) {
            fprintf(stderr, "parameter %s: give r:VR=VALUE or i:VR=VALUE\n", argv[i]);
            return 2;
        }
        fmi2Integer iv = (fmi2Integer)value;
        fmi2Status st = kind == 'r' ? fmi2SetReal(c, &vr, 1, &value) : fmi2SetInteger(c, &vr, 1, &iv);
        if (st > fmi2Warning) return 1;
    }
    if (fmi2ExitInitializationMode(c) > fmi2Warning) return 1;
    int refused = 0;
    for (int k = 0; k < n; k++) {
        double t = k * h, w = 2.0 * M_PI * f, y = 0.0;
        double u[3] = {amp * sin(w * t), amp * w * cos(w * t), -amp * w * w * sin(w * t)};
        if (k == n / 2) {
            double bad[3] = {u[0], u[1], NAN};
            fmi2SetReal(c, vr_in, 3, bad);
            if (fmi2DoStep(c, t, h, fmi2True) != fmi2OK) refused = 1;
        }
        fmi2SetReal(c, vr_in, 3, u);
        if (fmi2DoStep(c, t, h, fmi2True) > fmi2Warning) { fprintf(stderr, "doStep failed\n"); return 1; }
        fmi2GetReal(c, &vr_out, 1, &y);
        printf("%.17g,%.17g\n", t + h, y);
    }
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    fprintf(stderr, "nan_refused=%d\n", refused);
    fflush(stdout);
    fflush(stderr);
    _exit(refused ? 0 : 3);
}
