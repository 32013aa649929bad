/* The disturbance cases of the simulation study, Table 2, and custom amplitudes:
 * d1 = A1 sin(w1 t), d2 = A2 sin(w2 t), delta_f(x1, x2) = A3 sin(0.2 x1 + 0.1 x2). */
#ifndef FIAC_DISTURBANCES_H
#define FIAC_DISTURBANCES_H

#include "errors.h"
#include "parameters.h"

/* Amplitudes and angular frequencies of d1, d2 and the amplitude of delta_f. */
typedef struct {
    double d1_amplitude, d1_frequency, d2_amplitude, d2_frequency, df_amplitude;
} Disturbance;

#define CUSTOM 0
#define DISTURBANCE_FIELDS 5

/* The names of the fields of Disturbance, which are also the plant's parameter names. */
extern const char *const DISTURBANCE_NAMES[DISTURBANCE_FIELDS];

/* Mismatched disturbance d1(t)   (59), Table 2. */
double disturbance_d1(const Disturbance *disturbance, double t);
/* Matched disturbance d2(t)   (59), Table 2. */
double disturbance_d2(const Disturbance *disturbance, double t);
/* Model uncertainty delta_f(x1, x2)   (58), Table 2. */
double disturbance_delta_f(const Disturbance *disturbance, double x1, double x2);

/* The disturbance of a case: Table 2 for 1-3, the plant's amplitude/frequency values for 0. */
FiacStatus disturbance_for(int disturbance_case, const PlantParameters *values,
                           Disturbance *disturbance, FiacError *error);

/* The custom amplitude/frequency parameters that differ from their defaults although the case
 * (1-3) selects Table 2, which then ignores them: their names in names[], their count returned. */
int ignored_settings(int disturbance_case, const PlantParameters *values,
                     const PlantParameters *defaults, const char *names[DISTURBANCE_FIELDS]);

#endif
