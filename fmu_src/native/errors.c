/* The error texts of fiac/core/errors.py, and Python's float formatting they use. */
#include "errors.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

FiacStatus fiac_fail(FiacError *error, FiacStatus status, const char *format, ...)
{
    if (error != NULL) {
        va_list arguments;
        va_start(arguments, format);
        error->status = status;
        vsnprintf(error->message, sizeof error->message, format, arguments);
        va_end(arguments);
    }
    return status;
}

const char *fiac_repr(double value, char buffer[FIAC_REPR_SIZE])
{
    char scientific[FIAC_REPR_SIZE];
    char digits[20];
    int precision, exponent, count = 0, position = 0, i;
    const char *p;

    if (isnan(value)) {
        return strcpy(buffer, "nan");
    }
    if (isinf(value)) {
        return strcpy(buffer, value > 0 ? "inf" : "-inf");
    }
    /* The fewest significant digits that read back to the same double. */
    for (precision = 1; precision < 17; ++precision) {
        snprintf(scientific, sizeof scientific, "%.*e", precision - 1, value);
        if (strtod(scientific, NULL) == value) {
            break;
        }
    }
    snprintf(scientific, sizeof scientific, "%.*e", precision - 1, value);
    for (p = scientific; *p != 'e'; ++p) {
        if (*p >= '0' && *p <= '9') {
            digits[count++] = *p;
        }
    }
    exponent = atoi(p + 1);
    while (count > 1 && digits[count - 1] == '0') {
        --count;
    }
    if (signbit(value)) {
        buffer[position++] = '-';
    }
    if (exponent < -4 || exponent >= 16) { /* repr's switch to exponent notation */
        buffer[position++] = digits[0];
        if (count > 1) {
            buffer[position++] = '.';
            memcpy(buffer + position, digits + 1, (size_t)(count - 1));
            position += count - 1;
        }
        snprintf(buffer + position, (size_t)(FIAC_REPR_SIZE - position), "e%c%02d",
                 exponent < 0 ? '-' : '+', abs(exponent));
        return buffer;
    }
    if (exponent < 0) {
        buffer[position++] = '0';
        buffer[position++] = '.';
        for (i = -1; i > exponent; --i) {
            buffer[position++] = '0';
        }
        memcpy(buffer + position, digits, (size_t)count);
        position += count;
    } else {
        for (i = 0; i <= exponent; ++i) {
            buffer[position++] = i < count ? digits[i] : '0';
        }
        buffer[position++] = '.';
        if (count > exponent + 1) {
            memcpy(buffer + position, digits + exponent + 1, (size_t)(count - exponent - 1));
            position += count - exponent - 1;
        } else {
            buffer[position++] = '0';
        }
    }
    buffer[position] = '\0';
    return buffer;
}

const char *fiac_format_g(double value, int precision, char buffer[FIAC_REPR_SIZE])
{
    if (isnan(value)) {
        return strcpy(buffer, "nan");
    }
    snprintf(buffer, FIAC_REPR_SIZE, "%.*g", precision, value);
    return buffer;
}

FiacStatus parameter_error(FiacError *error, const char *name, const char *value_text,
                           const char *allowed)
{
    return fiac_fail(error, FIAC_PARAMETER_ERROR,
                     "parameter %s = %s is outside its allowed range %s", name, value_text,
                     allowed);
}

FiacStatus non_finite_input(FiacError *error, double time, const char *name, double value)
{
    char t[FIAC_REPR_SIZE], v[FIAC_REPR_SIZE];
    return fiac_fail(error, FIAC_NON_FINITE_INPUT, "t = %s s: input %s = %s is not finite",
                     fiac_format_g(time, 6, t), name, fiac_repr(value, v));
}

FiacStatus constraint_violation(FiacError *error, double time, const char *state, double value,
                                double lower, double upper)
{
    char t[FIAC_REPR_SIZE], v[FIAC_REPR_SIZE], lo[FIAC_REPR_SIZE], hi[FIAC_REPR_SIZE];
    return fiac_fail(error, FIAC_CONSTRAINT_VIOLATION,
                     "t = %s s: %s = %s has left its band (%s, %s)", fiac_format_g(time, 6, t),
                     state, fiac_format_g(value, 10, v), fiac_format_g(lower, 10, lo),
                     fiac_format_g(upper, 10, hi));
}
