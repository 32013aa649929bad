/* The substeps of a communication step, as fiac/core/substeps.py. */
#include "substeps.h"

#include <math.h>

FiacStatus substep_count(double h, double step_max, int *count, FiacError *error)
{
    double ratio = h / step_max - 1e-9;
    *count = 1;
    if (ratio <= 1.0) {
        return FIAC_OK;
    }
    if (ratio <= MAX_SUBSTEPS) {
        *count = (int)ceil(ratio);
        return FIAC_OK;
    }
    return fiac_fail(error, FIAC_FAILURE, "cannot divide a step of %g s into substeps of at "
                     "most %g s (more than %d substeps)", h, step_max, MAX_SUBSTEPS);
}
