/* The plant of the simulation study: (1) with (58)-(61).
 *   x1' = x2 + d1(t)
 *   x2' = f + delta_f + Lambda + B (u + d2(t)),  f = 0.2 sin(x1 + x2)          (1), (58)
 *   Lambda = -2 sin(t) x1 + zeta (x1 + x2) - sin(zeta) u                          (61)
 *   zeta' = -12 zeta + x1^2 + x2^2                                                (60)
 * FIACPlant steps it over a communication interval with u held, by classical RK4 on substeps
 * no longer than plant_step_max (fiac/core/plant.py). */
#ifndef FIAC_PLANT_H
#define FIAC_PLANT_H

#include "disturbances.h"
#include "errors.h"
#include "parameters.h"

typedef struct {
    PlantParameters parameters;
    Disturbance disturbance;
    double x1, x2, zeta;
} FIACPlant;

/* The known smooth function f(x1, x2) = 0.2 sin(x1 + x2)   (58). */
double nominal_dynamics(double x1, double x2);

/* (x1', x2', zeta') of the plant into rates[3]   (1), (58)-(61). */
void plant_derivatives(double t, double x1, double x2, double zeta, double u, double B,
                       const Disturbance *disturbance, double rates[3]);

/* A plant for the parameter values (checked as resolve does), states 0 until initialised. */
FiacStatus plant_create(FIACPlant *plant, const PlantParameters *values, FiacError *error);

/* Change parameters during a run to candidate (checked as retuned does: every value in
 * range, no fixed one changed); applies from the next step. The plant is unchanged on error. */
FiacStatus plant_retune(FIACPlant *plant, const PlantParameters *candidate, FiacError *error);

/* Set the states to their start values at t0. */
void plant_initialize(FIACPlant *plant, double t0);

/* Integrate over [t, t + h] with u held; the plant is unchanged on error. */
FiacStatus plant_step(FIACPlant *plant, double t, double h, double u, FiacError *error);

#endif
