/*
 * A do-nothing FMI 2.0 co-simulation FMU: the native transport floor of benchmarks/bench_cosim.py.
 *
 * Every variable is a Real held in the instance (value references 0 .. FLOOR_VARIABLES - 1);
 * fmi2GetReal and fmi2SetReal copy them, fmi2DoStep does nothing. The benchmark writes a
 * modelDescription with the inputs and outputs of the FIAC plant or controller around it, so
 * the fiac master runs it exactly as it runs the real FMUs: what remains is the cost of the
 * master and of the FMI calls themselves. Every other function of the interface answers
 * fmi2OK (or fmi2Error where it cannot), so any FMI 2.0 host loads it.
 */

#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define FLOOR_VARIABLES 64

typedef struct {
    fmi2Real values[FLOOR_VARIABLES];
    fmi2CallbackFreeMemory free_memory;
} Floor;

static int valid(const fmi2ValueReference vr[], size_t nvr) {
    size_t i;
    for (i = 0; i < nvr; i++)
        if (vr[i] >= FLOOR_VARIABLES) return 0;
    return 1;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String c_[]) {
    (void)on, (void)n, (void)c_;
    return c ? fmi2OK : fmi2Error;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean logging) {
    Floor *floor;
    (void)name, (void)guid, (void)resources, (void)visible, (void)logging;
    if (type != fmi2CoSimulation || !functions || !functions->allocateMemory) return NULL;
    floor = functions->allocateMemory(1, sizeof *floor);
    if (floor) floor->free_memory = functions->freeMemory;
    return floor;
}

void fmi2FreeInstance(fmi2Component c) {
    Floor *floor = c;
    if (floor && floor->free_memory) floor->free_memory(floor);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real d,
                               fmi2Boolean e, fmi2Real f) {
    (void)a, (void)b, (void)d, (void)e, (void)f;
    return c ? fmi2OK : fmi2Error;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return c ? fmi2OK : fmi2Error; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return c ? fmi2OK : fmi2Error; }
fmi2Status fmi2Terminate(fmi2Component c) { return c ? fmi2OK : fmi2Error; }

fmi2Status fmi2Reset(fmi2Component c) {
    Floor *floor = c;
    if (!floor) return fmi2Error;
    memset(floor->values, 0, sizeof floor->values);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Floor *floor = c;
    size_t i;
    if (!floor || !valid(vr, nvr)) return fmi2Error;
    for (i = 0; i < nvr; i++) value[i] = floor->values[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Floor *floor = c;
    size_t i;
    if (!floor || !valid(vr, nvr)) return fmi2Error;
    for (i = 0; i < nvr; i++) floor->values[vr[i]] = value[i];
    return fmi2OK;
}

#define NO_VALUES(function, type, qualifier)                                                 \
    fmi2Status function(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,           \
                        qualifier type value[]) {                                             \
        (void)vr, (void)value;                                                                \
        return c && nvr == 0 ? fmi2OK : fmi2Error;                                            \
    }

NO_VALUES(fmi2GetInteger, fmi2Integer, )
NO_VALUES(fmi2GetBoolean, fmi2Boolean, )
NO_VALUES(fmi2GetString, fmi2String, )
NO_VALUES(fmi2SetInteger, fmi2Integer, const)
NO_VALUES(fmi2SetBoolean, fmi2Boolean, const)
NO_VALUES(fmi2SetString, fmi2String, const)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c, (void)state;
    return fmi2Error;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    (void)c, (void)state;
    return fmi2Error;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c, (void)state;
    return fmi2Error;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c, (void)state, (void)size;
    return fmi2Error;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[],
                                 size_t size) {
    (void)c, (void)state, (void)bytes, (void)size;
    return fmi2Error;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state) {
    (void)c, (void)bytes, (void)size, (void)state;
    return fmi2Error;
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real du[], fmi2Real dz[]) {
    (void)c, (void)u, (void)nu, (void)z, (void)nz, (void)du, (void)dz;
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)c, (void)vr, (void)nvr, (void)order, (void)value;
    return fmi2Error;
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)c, (void)vr, (void)nvr, (void)order, (void)value;
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    (void)t, (void)h, (void)no_prior;
    return c ? fmi2OK : fmi2Error;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    (void)c;
    return fmi2Error;
}

#define NO_STATUS(function, type)                                                            \
    fmi2Status function(fmi2Component c, const fmi2StatusKind s, type *value) {               \
        (void)c, (void)s, (void)value;                                                        \
        return fmi2Discard;                                                                   \
    }

NO_STATUS(fmi2GetStatus, fmi2Status)
NO_STATUS(fmi2GetRealStatus, fmi2Real)
NO_STATUS(fmi2GetIntegerStatus, fmi2Integer)
NO_STATUS(fmi2GetBooleanStatus, fmi2Boolean)
NO_STATUS(fmi2GetStringStatus, fmi2String)
