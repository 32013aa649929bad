/* CPython 3.11's hypot and Python's min/max semantics (see pymath.h). */
#include "pymath.h"

#include <math.h>

#define VELTKAMP 134217729.0 /* 2^27 + 1: splits a double into two 26-bit halves */

/* csum += term with the rounding error added to *lost (csum stays the larger in magnitude). */
static void accumulate(double *csum, double *lost, double term)
{
    double previous = *csum;
    *csum += term;
    *lost += (previous - *csum) + term;
}

static void split(double x, double *high, double *low)
{
    double t = x * VELTKAMP;
    *high = t - (t - x);
    *low = x - *high;
}

/* The norm of |values| given their largest magnitude (CPython's vector_norm, n >= 2). */
static double vector_norm(const double *magnitudes, int count, double largest)
{
    double csum = 1.0, frac1 = 0.0, frac2 = 0.0, frac3 = 0.0, scale, h, high, low, x;
    int exponent, i;

    frexp(largest, &exponent);
    if (exponent < -1023) { /* ldexp(1, -exponent) would overflow: divide by the largest */
        for (i = 0; i < count; ++i) {
            x = magnitudes[i] / largest;
            accumulate(&csum, &frac1, x * x);
        }
        return largest * sqrt(csum - 1.0 + frac1);
    }
    scale = ldexp(1.0, -exponent); /* lossless scaling into [0.5, 1) */
    for (i = 0; i < count; ++i) {
        split(magnitudes[i] * scale, &high, &low);
        accumulate(&csum, &frac1, high * high);
        accumulate(&csum, &frac2, 2.0 * high * low);
        frac3 += low * low;
    }
    h = sqrt(csum - 1.0 + (frac1 + frac2 + frac3));
    split(h, &high, &low);
    accumulate(&csum, &frac1, -high * high);
    accumulate(&csum, &frac2, -2.0 * high * low);
    accumulate(&csum, &frac3, -low * low);
    x = csum - 1.0 + (frac1 + frac2 + frac3);
    return (h + x / (2.0 * h)) / scale; /* differential correction of the square root */
}

double python_hypot(double x, double y)
{
    double magnitudes[2];
    double largest = 0.0; /* the largest magnitude that is not NaN, as CPython finds it */
    int i;

    magnitudes[0] = fabs(x);
    magnitudes[1] = fabs(y);
    for (i = 0; i < 2; ++i) {
        if (magnitudes[i] > largest) {
            largest = magnitudes[i];
        }
    }
    if (isinf(largest)) { /* hypot(nan, inf) is inf */
        return largest;
    }
    if (isnan(magnitudes[0]) || isnan(magnitudes[1])) {
        return NAN;
    }
    if (largest == 0.0) {
        return largest;
    }
    return vector_norm(magnitudes, 2, largest);
}

double python_max(double a, double b)
{
    return b > a ? b : a;
}

double python_min(double a, double b)
{
    return b < a ? b : a;
}
