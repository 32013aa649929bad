/* The substeps of a communication step, shared by the controller and the plant
 * (fiac/core/substeps.py). */
#ifndef FIAC_SUBSTEPS_H
#define FIAC_SUBSTEPS_H

#include "errors.h"

/* The most substeps one communication step may take. */
#define MAX_SUBSTEPS 1000000

/* n = max(1, ceil(h / step_max - 1e-9)) into count; a FIAC_FAILURE (count 1) when
 * h / step_max is not a number or n would exceed MAX_SUBSTEPS. */
FiacStatus substep_count(double h, double step_max, int *count, FiacError *error);

#endif
