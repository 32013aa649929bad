/* Eq. (1), (58)-(61), operation for operation as fiac/core/plant.py. */
#include "plant.h"

#include <math.h>

#include "substeps.h"

double nominal_dynamics(double x1, double x2)
{
    return 0.2 * sin(x1 + x2); /* (58) */
}

void plant_derivatives(double t, double x1, double x2, double zeta, double u, double B,
                       const Disturbance *disturbance, double rates[3])
{
    double coupling = -2.0 * sin(t) * x1 + zeta * (x1 + x2) - sin(zeta) * u; /* (61) */
    rates[0] = x2 + disturbance_d1(disturbance, t);                           /* (1) */
    rates[1] = nominal_dynamics(x1, x2) + disturbance_delta_f(disturbance, x1, x2) + coupling
               + B * (u + disturbance_d2(disturbance, t)); /* (1), (58) */
    rates[2] = -12.0 * zeta + x1 * x1 + x2 * x2;          /* (60) */
}

FiacStatus plant_create(FIACPlant *plant, const PlantParameters *values, FiacError *error)
{
    FiacStatus status = resolve_plant(values, error);
    if (status != FIAC_OK) {
        return status;
    }
    status = disturbance_for(values->disturbance_case, values, &plant->disturbance, error);
    if (status != FIAC_OK) {
        return status;
    }
    plant->parameters = *values;
    plant->x1 = plant->x2 = plant->zeta = 0.0;
    return FIAC_OK;
}

FiacStatus plant_retune(FIACPlant *plant, const PlantParameters *candidate, FiacError *error)
{
    Disturbance disturbance;
    FiacStatus status = retuned_plant(&plant->parameters, candidate, error);
    if (status == FIAC_OK) {
        status = disturbance_for(candidate->disturbance_case, candidate, &disturbance, error);
    }
    if (status == FIAC_OK) {
        plant->parameters = *candidate;
        plant->disturbance = disturbance;
    }
    return status;
}

void plant_initialize(FIACPlant *plant, double t0)
{
    (void)t0;
    plant->x1 = plant->parameters.x1_start;
    plant->x2 = plant->parameters.x2_start;
    plant->zeta = plant->parameters.zeta_start;
}

FiacStatus plant_step(FIACPlant *plant, double t, double h, double u, FiacError *error)
{
    double x1 = plant->x1, x2 = plant->x2, zeta = plant->zeta, dt, ti, tm;
    double a[3], b[3], c[3], e[3];
    double B = plant->parameters.B;
    const Disturbance *d = &plant->disturbance;
    char text[3][FIAC_REPR_SIZE], when[FIAC_REPR_SIZE];
    int n, i;
    FiacStatus status;

    if (!isfinite(u)) {
        return non_finite_input(error, t, "u", u);
    }
    status = substep_count(h, plant->parameters.plant_step_max, &n, error);
    if (status != FIAC_OK) {
        return status;
    }
    dt = h / n;
    for (i = 0; i < n; ++i) { /* classical RK4 with u held */
        ti = t + i * dt;
        plant_derivatives(ti, x1, x2, zeta, u, B, d, a);
        tm = ti + 0.5 * dt;
        plant_derivatives(tm, x1 + 0.5 * dt * a[0], x2 + 0.5 * dt * a[1],
                          zeta + 0.5 * dt * a[2], u, B, d, b);
        plant_derivatives(tm, x1 + 0.5 * dt * b[0], x2 + 0.5 * dt * b[1],
                          zeta + 0.5 * dt * b[2], u, B, d, c);
        plant_derivatives(ti + dt, x1 + dt * c[0], x2 + dt * c[1], zeta + dt * c[2], u, B, d, e);
        x1 += dt / 6.0 * (a[0] + 2.0 * b[0] + 2.0 * c[0] + e[0]);
        x2 += dt / 6.0 * (a[1] + 2.0 * b[1] + 2.0 * c[1] + e[1]);
        zeta += dt / 6.0 * (a[2] + 2.0 * b[2] + 2.0 * c[2] + e[2]);
    }
    if (!(isfinite(x1) && isfinite(x2) && isfinite(zeta))) {
        return fiac_fail(error, FIAC_FAILURE,
                         "t = %s s: the plant diverged (x1 = %s, x2 = %s, zeta = %s)",
                         fiac_format_g(t + h, 6, when), fiac_repr(x1, text[0]),
                         fiac_repr(x2, text[1]), fiac_repr(zeta, text[2]));
    }
    plant->x1 = x1;
    plant->x2 = x2;
    plant->zeta = zeta;
    return FIAC_OK;
}
