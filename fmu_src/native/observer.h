/* The disturbance observer for the mismatched disturbance d1, (17):
 * d1_hat = alpha_d1 + L x1,  alpha_d1' = -L d1_hat - L x2. */
#ifndef FIAC_OBSERVER_H
#define FIAC_OBSERVER_H

/* d1_hat = alpha_d1 + L x1   (17). */
double disturbance_estimate(double observer_state, double gain, double x1);

/* alpha_d1' = -L (d1_hat + x2)   (17). */
double observer_state_rate(double estimate, double gain, double x2);

/* alpha_d1(0) such that d1_hat(0) = 0. */
double initial_observer_state(double gain, double x1);

#endif
