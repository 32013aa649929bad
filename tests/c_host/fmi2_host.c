/*
 * A minimal FMI 2.0 co-simulation host in C: the closed loop FIACPlant -> FIACController.
 *
 * Usage: fmi2_host PLANT_DIR CONTROLLER_DIR STOP_TIME STEP_SIZE OUTPUT_CSV
 *
 * PLANT_DIR and CONTROLLER_DIR are extracted FMUs. For each, the host reads the GUID and the
 * value references it needs from modelDescription.xml, dlopens
 * binaries/linux64/<modelIdentifier>.so and instantiates it with the resources URI. It then
 * runs setup/enter/exit initialisation (the controller sees the plant's x(t0) before it
 * leaves initialisation), steps the loop in Gauss-Seidel order (plant over [t, t+h] with u(t),
 * then the controller given x(t+h)), writes t, x1, x2, zeta, u per communication point,
 * and terminates, frees and dlcloses both. Any status other than fmi2OK ends the run with
 * exit status 1 (after fmi2Fatal nothing more is called on the instance).
 *
 * pythonfmu's binary embeds Python without linking libpython: run with LD_PRELOAD set to the
 * interpreter's libpython, PYTHONHOME and an empty PYTHONPATH (see fiac.hostenv).
 */

#define _POSIX_C_SOURCE 200809L

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- The FMI 2.0 types and functions used here (fmi2TypesPlatform.h, fmi2FunctionTypes.h). */

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                     const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef void (*FreeInstance)(fmi2Component);
typedef fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                      fmi2Boolean, fmi2Real);
typedef fmi2Status (*ComponentFunction)(fmi2Component);
typedef fmi2Status (*GetSetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

/* ---- One loaded FMU. */

typedef struct {
    const char *name;
    void *library;
    fmi2Component component;
    int fatal;
    Instantiate instantiate;
    FreeInstance freeInstance;
    SetupExperiment setupExperiment;
    ComponentFunction enterInitializationMode, exitInitializationMode, terminate;
    GetSetReal getReal, setReal;
    DoStep doStep;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    static const char *labels[] = {"OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"};
    va_list args;
    (void)env;
    fprintf(stderr, "[%s] %s (%s): ", status <= fmi2Pending ? labels[status] : "?",
            instance ? instance : "", category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message ? message : "", args);
    va_end(args);
    fputc('\n', stderr);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static char *read_file(const char *path) {
    FILE *file = fopen(path, "rb");
    char *text;
    long size;
    if (!file) return NULL;
    fseek(file, 0, SEEK_END);
    size = ftell(file);
    rewind(file);
    text = malloc((size_t)size + 1);
    if (text && fread(text, 1, (size_t)size, file) != (size_t)size) {
        free(text);
        text = NULL;
    }
    if (text) text[size] = '\0';
    fclose(file);
    return text;
}

/* The value of attribute `attribute` in the first element after `anchor` (or the whole text). */
static int find_attribute(const char *xml, const char *anchor, const char *attribute,
                          char *value, size_t size) {
    char key[128];
    const char *start = anchor ? strstr(xml, anchor) : xml, *end;
    if (!start) return 0;
    snprintf(key, sizeof key, " %s=\"", attribute);
    start = strstr(start, key);
    if (!start) return 0;
    start += strlen(key);
    end = strchr(start, '"');
    if (!end || (size_t)(end - start) >= size) return 0;
    memcpy(value, start, (size_t)(end - start));
    value[end - start] = '\0';
    return 1;
}

static int value_reference(const char *xml, const char *variable, fmi2ValueReference *vr) {
    char anchor[160], text[32];
    snprintf(anchor, sizeof anchor, "<ScalarVariable name=\"%s\"", variable);
    if (!find_attribute(xml, anchor, "valueReference", text, sizeof text)) {
        fprintf(stderr, "no variable %s in the model description\n", variable);
        return 0;
    }
    *vr = (fmi2ValueReference)strtoul(text, NULL, 10);
    return 1;
}

static void *symbol(Fmu *fmu, const char *name) {
    void *address = dlsym(fmu->library, name);
    if (!address) fprintf(stderr, "%s: missing %s\n", fmu->name, name);
    return address;
}

/* Load and instantiate the FMU extracted in `directory`; read the value references of names. */
static int load(Fmu *fmu, const char *directory, const char **names, fmi2ValueReference *vrs,
                int count) {
    char path[4096], guid[128], identifier[128], uri[4200];
    char *xml;
    int i, ok;
    snprintf(path, sizeof path, "%s/modelDescription.xml", directory);
    xml = read_file(path);
    if (!xml) {
        fprintf(stderr, "cannot read %s\n", path);
        return 0;
    }
    ok = find_attribute(xml, "<fmiModelDescription", "guid", guid, sizeof guid) &&
         find_attribute(xml, "<CoSimulation", "modelIdentifier", identifier, sizeof identifier);
    for (i = 0; ok && i < count; i++) ok = value_reference(xml, names[i], &vrs[i]);
    free(xml);
    if (!ok) return 0;

    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", directory, identifier);
    fmu->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!fmu->library) {
        fprintf(stderr, "dlopen %s: %s\n", path, dlerror());
        return 0;
    }
    fmu->instantiate = (Instantiate)symbol(fmu, "fmi2Instantiate");
    fmu->freeInstance = (FreeInstance)symbol(fmu, "fmi2FreeInstance");
    fmu->setupExperiment = (SetupExperiment)symbol(fmu, "fmi2SetupExperiment");
    fmu->enterInitializationMode =
        (ComponentFunction)symbol(fmu, "fmi2EnterInitializationMode");
    fmu->exitInitializationMode =
        (ComponentFunction)symbol(fmu, "fmi2ExitInitializationMode");
    fmu->terminate = (ComponentFunction)symbol(fmu, "fmi2Terminate");
    fmu->getReal = (GetSetReal)symbol(fmu, "fmi2GetReal");
    fmu->setReal = (GetSetReal)symbol(fmu, "fmi2SetReal");
    fmu->doStep = (DoStep)symbol(fmu, "fmi2DoStep");
    if (!fmu->instantiate || !fmu->freeInstance || !fmu->setupExperiment ||
        !fmu->enterInitializationMode || !fmu->exitInitializationMode || !fmu->terminate ||
        !fmu->getReal || !fmu->setReal || !fmu->doStep)
        return 0;

    snprintf(uri, sizeof uri, "file://%s/resources", directory);
    fmu->component = fmu->instantiate(fmu->name, fmi2CoSimulation, guid, uri, &callbacks, 0, 1);
    if (!fmu->component) {
        fprintf(stderr, "%s: fmi2Instantiate failed\n", fmu->name);
        return 0;
    }
    return 1;
}

/* Report a status other than fmi2OK; remember fmi2Fatal (nothing may be called after it). */
static int check(Fmu *fmu, const char *function, fmi2Status status) {
    if (status == fmi2OK) return 1;
    fprintf(stderr, "%s: %s returned status %d\n", fmu->name, function, (int)status);
    if (status >= fmi2Error) fmu->fatal = 1;
    return 0;
}

/* fmi2Terminate and fmi2FreeInstance, unless the instance ended fatal. */
static void unload(Fmu *fmu) {
    if (fmu->component && !fmu->fatal) {
        check(fmu, "fmi2Terminate", fmu->terminate(fmu->component));
        if (!fmu->fatal) fmu->freeInstance(fmu->component);
    }
    /* After fmi2Fatal the instance is abandoned and its library stays loaded. */
    if (fmu->library && !fmu->fatal) dlclose(fmu->library);
}

enum { U, X1, X2, ZETA };

int main(int argc, char **argv) {
    static const char *plant_names[] = {"u", "x1", "x2", "zeta"};
    static const char *controller_names[] = {"u", "x1", "x2"};
    Fmu plant = {.name = "plant"}, controller = {.name = "controller"};
    fmi2ValueReference pv[4], cv[3];
    fmi2Real x[3], u, t = 0.0, stop, h;
    FILE *out;
    int ok, steps = 0;

    if (argc != 6) {
        fprintf(stderr, "usage: %s PLANT_DIR CONTROLLER_DIR STOP_TIME STEP_SIZE OUTPUT_CSV\n",
                argv[0]);
        return 2;
    }
    stop = strtod(argv[3], NULL);
    h = strtod(argv[4], NULL);
    if (!(h > 0.0) || !(stop > 0.0)) {
        fprintf(stderr, "STOP_TIME and STEP_SIZE must be positive\n");
        return 2;
    }
    out = fopen(argv[5], "w");
    if (!out) {
        fprintf(stderr, "cannot write %s\n", argv[5]);
        return 2;
    }
    fprintf(out, "time,x1,x2,zeta,u\n");

    ok = load(&plant, argv[1], plant_names, pv, 4) &&
         load(&controller, argv[2], controller_names, cv, 3);

    /* Initialisation: plant first (x(t0) from its parameters), then the controller, whose
     * u(t0) is computed from the plant's x(t0) in fmi2ExitInitializationMode. */
    ok = ok && check(&plant, "fmi2SetupExperiment",
                     plant.setupExperiment(plant.component, 0, 0.0, t, 1, stop));
    ok = ok && check(&controller, "fmi2SetupExperiment",
                     controller.setupExperiment(controller.component, 0, 0.0, t, 1, stop));
    ok = ok && check(&plant, "fmi2EnterInitializationMode",
                     plant.enterInitializationMode(plant.component));
    ok = ok && check(&controller, "fmi2EnterInitializationMode",
                     controller.enterInitializationMode(controller.component));
    ok = ok && check(&plant, "fmi2ExitInitializationMode",
                     plant.exitInitializationMode(plant.component));
    ok = ok && check(&plant, "fmi2GetReal", plant.getReal(plant.component, &pv[X1], 3, x));
    ok = ok && check(&controller, "fmi2SetReal",
                     controller.setReal(controller.component, &cv[X1], 2, x));
    ok = ok && check(&controller, "fmi2ExitInitializationMode",
                     controller.exitInitializationMode(controller.component));
    ok = ok && check(&controller, "fmi2GetReal",
                     controller.getReal(controller.component, &cv[U], 1, &u));
    if (ok) fprintf(out, "%.17g,%.17g,%.17g,%.17g,%.17g\n", t, x[0], x[1], x[2], u);

    /* The loop, Gauss-Seidel: plant over [t, t+h] with u(t), controller given x(t+h). */
    while (ok && t < stop - 0.5 * h) {
        ok = check(&plant, "fmi2SetReal", plant.setReal(plant.component, &pv[U], 1, &u)) &&
             check(&plant, "fmi2DoStep", plant.doStep(plant.component, t, h, 1)) &&
             check(&plant, "fmi2GetReal", plant.getReal(plant.component, &pv[X1], 3, x)) &&
             check(&controller, "fmi2SetReal",
                   controller.setReal(controller.component, &cv[X1], 2, x)) &&
             check(&controller, "fmi2DoStep",
                   controller.doStep(controller.component, t, h, 1)) &&
             check(&controller, "fmi2GetReal",
                   controller.getReal(controller.component, &cv[U], 1, &u));
        t += h;
        steps++;
        if (ok) fprintf(out, "%.17g,%.17g,%.17g,%.17g,%.17g\n", t, x[0], x[1], x[2], u);
    }
    fclose(out);

    unload(&controller);
    unload(&plant);
    if (ok) fprintf(stderr, "%d steps to t = %.17g\n", steps, t);
    return ok ? 0 : 1;
}
