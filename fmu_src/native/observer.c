/* Eq. (17), operation for operation as fiac/core/observer.py. */
#include "observer.h"

double disturbance_estimate(double observer_state, double gain, double x1)
{
    return observer_state + gain * x1; /* (17) */
}

double observer_state_rate(double estimate, double gain, double x2)
{
    return -gain * (estimate + x2); /* (17) */
}

double initial_observer_state(double gain, double x1)
{
    return -gain * x1;
}
