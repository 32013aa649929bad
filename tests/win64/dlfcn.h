/*
 * dlopen/dlsym/dlclose/dlerror over LoadLibrary for the suite's C host (tests/c_host/) built
 * for win64 with MinGW-w64, which has no <dlfcn.h>: tests/test_native_win64.py puts this
 * folder first on the include path, so the host's sources compile unchanged.
 *
 * The host names the FMI 2.0 Linux binary, <FMU>/binaries/linux64/<id>.so; the Windows binary
 * of the same FMU is <FMU>/binaries/win64/<id>.dll (FMI 2.0, section 2.1), so dlopen maps the
 * one path to the other before loading it.
 */

#ifndef FIAC_WIN64_DLFCN_H
#define FIAC_WIN64_DLFCN_H

#include <stdio.h>
#include <string.h>
#include <windows.h>

#define RTLD_LAZY 0x1
#define RTLD_NOW 0x2
#define RTLD_LOCAL 0x0
#define RTLD_GLOBAL 0x100

static char dlfcn_win64_error[600];

/* The win64 binary of the FMU whose linux64 binary is `path` (or `path` itself). */
static void dlfcn_win64_path(const char *path, char *windows, size_t size) {
    static const char linux64[] = "/binaries/linux64/", win64[] = "/binaries/win64/";
    const char *folder = strstr(path, linux64);
    size_t length = strlen(path);
    if (!folder || length < 3 || strcmp(path + length - 3, ".so") != 0) {
        snprintf(windows, size, "%s", path);
        return;
    }
    snprintf(windows, size, "%.*s%s%.*s.dll", (int)(folder - path), path, win64,
             (int)(length - 3 - (size_t)(folder - path) - (sizeof linux64 - 1)),
             folder + sizeof linux64 - 1);
}

static void *dlopen(const char *path, int mode) {
    char windows[4096];
    HMODULE module;
    (void)mode;
    dlfcn_win64_path(path, windows, sizeof windows);
    module = LoadLibraryA(windows);
    if (!module)
        snprintf(dlfcn_win64_error, sizeof dlfcn_win64_error, "LoadLibrary %s: error %lu",
                 windows, (unsigned long)GetLastError());
    return (void *)module;
}

static void *dlsym(void *library, const char *name) {
    FARPROC address = GetProcAddress((HMODULE)library, name);
    void *pointer;
    memcpy(&pointer, &address, sizeof pointer);
    return pointer;
}

static int dlclose(void *library) { return FreeLibrary((HMODULE)library) ? 0 : 1; }

static char *dlerror(void) { return dlfcn_win64_error; }

#endif
