/* Eq. (63), operation for operation as fiac/core/bounds.py. */
#include "bounds.h"

#include <math.h>

Bands bands(double t)
{
    double e = exp(-t);
    Bands b;
    b.b1_lower = -e - 1.0;      /* b1_lower = -e^{-t} - 1   (63) */
    b.b1_upper = 5.0 * e + 1.0; /* b1_upper = 5 e^{-t} + 1 */
    b.b2_lower = -6.0 * e - 1.0; /* b2_lower = -6 e^{-t} - 1 */
    b.b2_upper = 2.0 * e + 1.0; /* b2_upper = 2 e^{-t} + 1 */
    b.x_d = 2.0 * e;            /* x_d = 2 e^{-t} */
    b.b1_lower_rate = e;
    b.b1_upper_rate = -5.0 * e;
    b.b2_lower_rate = 6.0 * e;
    b.b2_upper_rate = -2.0 * e;
    b.x_d_rate = -2.0 * e;
    return b;
}
