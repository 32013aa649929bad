/* Eq. (20), (51), (62), operation for operation as fiac/core/dynamic_signal.py. */
#include "dynamic_signal.h"

#include <math.h>

double rho(double x1, double x2)
{
    return x1 * x1 + x2 * x2;
}

double dynamic_signal_rate(double r, double gamma0, double rho_value)
{
    return rho_value - gamma0 * r; /* (20), (62) */
}

double phi_rho(double s, double rho_value, double eps_rho, double gamma_r)
{
    /* 16 rho/(Gamma_r eps_rho) tanh(y) tanh(y)/y with y = s/eps_rho   (51) */
    double y = s / eps_rho;
    double t;
    if (y == 0.0) {
        return 0.0;
    }
    t = tanh(y);
    return 16.0 * rho_value / (gamma_r * eps_rho) * t * (t / y);
}
