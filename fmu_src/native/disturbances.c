/* Table 2, operation for operation as fiac/core/disturbances.py. */
#include "disturbances.h"

#include <math.h>
#include <stdio.h>

const char *const DISTURBANCE_NAMES[DISTURBANCE_FIELDS] = {
    "d1_amplitude", "d1_frequency", "d2_amplitude", "d2_frequency", "df_amplitude"};

/* Table 2 of the paper: the three cases. */
static const Disturbance TABLE_2[4] = {
    {0.0, 0.0, 0.0, 0.0, 0.0}, /* (case 0 is custom) */
    {0.1, 0.1, 0.2, 0.2, 0.1},
    {0.5, 0.1, 1.0, 0.2, 0.5},
    {1.0, 0.1, 2.0, 0.2, 1.0},
};

double disturbance_d1(const Disturbance *disturbance, double t)
{
    return disturbance->d1_amplitude * sin(disturbance->d1_frequency * t); /* (59) */
}

double disturbance_d2(const Disturbance *disturbance, double t)
{
    return disturbance->d2_amplitude * sin(disturbance->d2_frequency * t); /* (59) */
}

double disturbance_delta_f(const Disturbance *disturbance, double x1, double x2)
{
    return disturbance->df_amplitude * sin(0.2 * x1 + 0.1 * x2); /* (58) */
}

/* The custom amplitude and frequency values of the plant, in the order of DISTURBANCE_NAMES. */
static void custom_values(const PlantParameters *values, double fields[DISTURBANCE_FIELDS])
{
    fields[0] = values->d1_amplitude;
    fields[1] = values->d1_frequency;
    fields[2] = values->d2_amplitude;
    fields[3] = values->d2_frequency;
    fields[4] = values->df_amplitude;
}

FiacStatus disturbance_for(int disturbance_case, const PlantParameters *values,
                           Disturbance *disturbance, FiacError *error)
{
    char text[FIAC_REPR_SIZE];
    if (disturbance_case == CUSTOM) {
        double fields[DISTURBANCE_FIELDS];
        custom_values(values, fields);
        disturbance->d1_amplitude = fields[0];
        disturbance->d1_frequency = fields[1];
        disturbance->d2_amplitude = fields[2];
        disturbance->d2_frequency = fields[3];
        disturbance->df_amplitude = fields[4];
        return FIAC_OK;
    }
    if (disturbance_case >= 1 && disturbance_case <= 3) {
        *disturbance = TABLE_2[disturbance_case];
        return FIAC_OK;
    }
    snprintf(text, sizeof text, "%d", disturbance_case);
    return parameter_error(error, "disturbance_case", text, "{0, 1, 2, 3}");
}

int ignored_settings(int disturbance_case, const PlantParameters *values,
                     const PlantParameters *defaults, const char *names[DISTURBANCE_FIELDS])
{
    double a[DISTURBANCE_FIELDS], b[DISTURBANCE_FIELDS];
    int count = 0, i;
    if (disturbance_case == CUSTOM) {
        return 0;
    }
    custom_values(values, a);
    custom_values(defaults, b);
    for (i = 0; i < DISTURBANCE_FIELDS; ++i) {
        if (a[i] != b[i]) {
            names[count++] = DISTURBANCE_NAMES[i];
        }
    }
    return count;
}
