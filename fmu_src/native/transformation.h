/* The nonlinear error transformation (12) with its derivatives mu and L (15), (19):
 * s = tan(pi/2 (2 v - upper - lower) / (upper - lower)) for a state v in its band. */
#ifndef FIAC_TRANSFORMATION_H
#define FIAC_TRANSFORMATION_H

#include "errors.h"
#include "pymath.h"

#define HALF_PI (0.5 * PYTHON_PI)

/* The argument of tan in (12); inside the band it lies in (-pi/2, pi/2). */
double angle(double v, double lower, double upper);

/* The angle of (12) in *theta, or a ConstraintViolation when v is at or beyond its band. */
FiacStatus checked_angle(double time, const char *state, double v, double lower, double upper,
                         double *theta, FiacError *error);

/* mu = ds/dv = (1 + s^2) pi / (upper - lower)   (15), (19). */
double mu(double s, double lower, double upper);

/* L/mu in its bounded form ((lower - v) upper' + (v - upper) lower') / (upper - lower). */
double band_rate_over_mu(double v, double lower, double upper, double lower_rate,
                         double upper_rate);

/* L = mu (L/mu). */
double band_rate(double v, double s, double lower, double upper, double lower_rate,
                 double upper_rate);

/* z = T(a) - T(b) and q = (a - b)/z without cancellation (the corrected formulation). */
void difference_and_slope(double theta_a, double theta_b, double a, double b, double lower,
                          double upper, double *z, double *q);

#endif
