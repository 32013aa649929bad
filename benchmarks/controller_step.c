/*
 * The time of one controller step through the FMU's own FMI 2.0 functions, from C.
 *
 * Usage: controller_step PLANT_DIR CONTROLLER_DIR STEPS REPEATS
 *
 * Runs the closed loop of the two extracted FMUs for STEPS steps of 1 ms (disturbance case 1,
 * default controller) and records the plant's x1, x2. Then, REPEATS times, a fresh controller
 * instance is initialised at x(0) and stepped along the recorded measurement, each step being
 * what a host does: fmi2SetReal(x1, x2), fmi2DoStep, fmi2GetReal(u). Prints the median time of
 * one such step over the repeats, in microseconds, as "controller step: T us". Uses the loader
 * of the suite's C host (tests/c_host/fmi2_fmu.c).
 */

#define _POSIX_C_SOURCE 200809L

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2_fmu.h"

static const double H = 1e-3;

static double seconds(void) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

static int compare(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int initialise(const Fmu *fmu, fmi2Component c, const fmi2ValueReference *inputs,
                      const double *values) {
    return fmu->setupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK &&
           fmu->enterInitializationMode(c) == fmi2OK &&
           (!inputs || fmu->setReal(c, inputs, 2, values) == fmi2OK) &&
           fmu->exitInitializationMode(c) == fmi2OK;
}

/* The closed loop: x[2 k], x[2 k + 1] = x1, x2 at t_k, k = 0 .. steps. */
static int record(const Fmu *plant, const Fmu *controller, long steps, double *x) {
    Log plant_log = LOG_INIT(&plant_log), controller_log = LOG_INIT(&controller_log);
    fmi2Component p = fmu_instantiate(plant, "plant", &plant_log, fmi2False);
    fmi2Component c = fmu_instantiate(controller, "controller", &controller_log, fmi2False);
    fmi2ValueReference px[2] = {fmu_variable(plant, "x1")->vr, fmu_variable(plant, "x2")->vr};
    fmi2ValueReference pu = fmu_variable(plant, "u")->vr;
    fmi2ValueReference cx[2] = {fmu_variable(controller, "x1")->vr,
                                fmu_variable(controller, "x2")->vr};
    fmi2ValueReference cu = fmu_variable(controller, "u")->vr;
    double u = 0.0;
    long k;
    int ok = p && c && initialise(plant, p, NULL, NULL) &&
             plant->getReal(p, px, 2, x) == fmi2OK && initialise(controller, c, cx, x) &&
             controller->getReal(c, &cu, 1, &u) == fmi2OK;
    for (k = 0; ok && k < steps; k++)
        ok = plant->setReal(p, &pu, 1, &u) == fmi2OK &&
             plant->doStep(p, (double)k * H, H, fmi2True) == fmi2OK &&
             plant->getReal(p, px, 2, x + 2 * (k + 1)) == fmi2OK &&
             controller->setReal(c, cx, 2, x + 2 * (k + 1)) == fmi2OK &&
             controller->doStep(c, (double)k * H, H, fmi2True) == fmi2OK &&
             controller->getReal(c, &cu, 1, &u) == fmi2OK;
    if (c) controller->freeInstance(c);
    if (p) plant->freeInstance(p);
    return ok;
}

int main(int argc, char **argv) {
    Fmu *plant, *controller;
    double *x, *times;
    long steps, k;
    int repeats, i, ok;
    if (argc != 5 || (steps = strtol(argv[3], NULL, 10)) < 1 ||
        (repeats = (int)strtol(argv[4], NULL, 10)) < 1) {
        fprintf(stderr, "usage: %s PLANT_DIR CONTROLLER_DIR STEPS REPEATS\n", argv[0]);
        return 2;
    }
    plant = calloc(1, sizeof *plant);
    controller = calloc(1, sizeof *controller);
    x = malloc(sizeof(double) * 2 * (size_t)(steps + 1));
    times = malloc(sizeof(double) * (size_t)repeats);
    ok = plant && controller && x && times && fmu_load(plant, "plant", argv[1]) &&
         fmu_load(controller, "controller", argv[2]) && record(plant, controller, steps, x);
    for (i = 0; ok && i < repeats; i++) {
        Log log = LOG_INIT(&log);
        fmi2Component c = fmu_instantiate(controller, "timed", &log, fmi2False);
        fmi2ValueReference cx[2] = {fmu_variable(controller, "x1")->vr,
                                    fmu_variable(controller, "x2")->vr};
        fmi2ValueReference cu = fmu_variable(controller, "u")->vr;
        double u = 0.0, clock;
        ok = c && initialise(controller, c, cx, x);
        clock = seconds();
        for (k = 0; ok && k < steps; k++)
            ok = controller->setReal(c, cx, 2, x + 2 * (k + 1)) == fmi2OK &&
                 controller->doStep(c, (double)k * H, H, fmi2True) == fmi2OK &&
                 controller->getReal(c, &cu, 1, &u) == fmi2OK;
        times[i] = (seconds() - clock) / (double)steps;
        if (c) controller->freeInstance(c);
    }
    if (ok) {
        qsort(times, (size_t)repeats, sizeof *times, compare);
        printf("controller step: %.4f us\n", times[repeats / 2] * 1e6);
    } else {
        fprintf(stderr, "the controller did not run\n");
    }
    if (plant) fmu_unload(plant);
    if (controller) fmu_unload(controller);
    free(plant);
    free(controller);
    free(x);
    free(times);
    return ok ? 0 : 1;
}
