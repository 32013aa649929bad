/* The time-varying state constraints and the desired signal of the simulation study, (63). */
#ifndef FIAC_BOUNDS_H
#define FIAC_BOUNDS_H

/* The bands of x1 and x2, the reference x_d, and their time derivatives at one instant. */
typedef struct {
    double b1_lower, b1_upper, b2_lower, b2_upper, x_d;
    double b1_lower_rate, b1_upper_rate, b2_lower_rate, b2_upper_rate, x_d_rate;
} Bands;

/* (63) and its time derivative at time t. */
Bands bands(double t);

#endif
