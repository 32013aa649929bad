/* The dynamic signal r, (20)/(62), and the term phi_rho it feeds into the control, (51). */
#ifndef FIAC_DYNAMIC_SIGNAL_H
#define FIAC_DYNAMIC_SIGNAL_H

/* rho(x1, x2) = x1^2 + x2^2   (Assumption 3). */
double rho(double x1, double x2);

/* r' = -gamma0 r + rho   (20), (62). */
double dynamic_signal_rate(double r, double gamma0, double rho_value);

/* phi_rho = 16 rho tanh^2(s/eps_rho) / (Gamma_r s)   (51), 0 at s = 0. */
double phi_rho(double s, double rho_value, double eps_rho, double gamma_r);

#endif
