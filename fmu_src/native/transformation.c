/* Eq. (12), (15), (19), operation for operation as fiac/core/transformation.py. */
#include "transformation.h"

#include <math.h>

double angle(double v, double lower, double upper)
{
    return HALF_PI * (2.0 * v - upper - lower) / (upper - lower); /* (12) */
}

FiacStatus checked_angle(double time, const char *state, double v, double lower, double upper,
                         double *theta, FiacError *error)
{
    /* tan past +-pi/2 wraps round and flips sign silently: checked at every use */
    *theta = angle(v, lower, upper);
    if (!(-HALF_PI < *theta && *theta < HALF_PI) || !(lower < v && v < upper)) {
        return constraint_violation(error, time, state, v, lower, upper);
    }
    return FIAC_OK;
}

double mu(double s, double lower, double upper)
{
    return (1.0 + s * s) * PYTHON_PI / (upper - lower); /* (15), (19) */
}

double band_rate_over_mu(double v, double lower, double upper, double lower_rate,
                         double upper_rate)
{
    return ((lower - v) * upper_rate + (v - upper) * lower_rate) / (upper - lower);
}

double band_rate(double v, double s, double lower, double upper, double lower_rate,
                 double upper_rate)
{
    return mu(s, lower, upper) * band_rate_over_mu(v, lower, upper, lower_rate, upper_rate);
}

void difference_and_slope(double theta_a, double theta_b, double a, double b, double lower,
                          double upper, double *z, double *q)
{
    /* tan a - tan b = sin(a - b)/(cos a cos b), a - b = k (a - b) with k = pi/(upper - lower) */
    double k = PYTHON_PI / (upper - lower);
    double cos_product = cos(theta_a) * cos(theta_b);
    double y = k * (a - b);
    double sin_y = sin(y);
    double ratio = y == 0.0 ? 1.0 : y / sin_y;
    *z = sin_y / cos_product;
    *q = cos_product / k * ratio;
}
