/* The BIAS-RBFNN, (8)-(9): 81 Gaussian nodes on the grid {-1, 0, 1}^4, plus a bias.
 * Node j has centre (c[a], c[b], c[c], c[d]) with j = 27a + 9b + 3c + d. */
#ifndef FIAC_RBFNN_H
#define FIAC_RBFNN_H

#define RBFNN_INPUTS 4
#define RBFNN_NODES 81

/* The network with width sigma and bias b. */
typedef struct {
    double bias;
    double inverse_width_squared;
} BiasRBFNN;

/* The network of width sigma and bias b (BiasRBFNN.__init__). */
BiasRBFNN bias_rbfnn(double width, double bias);

/* Phi(Z) for Z = (z1, z2, z3, z4) into activations[81]   (8), (9). */
void rbfnn_evaluate(const BiasRBFNN *network, double z1, double z2, double z3, double z4,
                    double activations[RBFNN_NODES]);

#endif
