/* What the Python core computes with CPython 3.11's own algorithms rather than the C library's,
 * and Python builtins whose exact semantics the C core needs (min, max). */
#ifndef FIAC_PYMATH_H
#define FIAC_PYMATH_H

/* math.pi */
#define PYTHON_PI 3.141592653589793

/* math.hypot(x, y) of CPython 3.10/3.11 (Modules/mathmodule.c, vector_norm): scaled,
 * Veltkamp-split squares, compensated sum, one differential correction of the square root.
 * Not libm's hypot, which differs in the last bit. */
double python_hypot(double x, double y);

/* max(a, b) and min(a, b) of Python: the first argument unless the second compares greater
 * (smaller), so a NaN first argument is returned as it is. */
double python_max(double a, double b);
double python_min(double a, double b);

#endif
