/*
 * A plain FMI 2.0 Co-Simulation host in C: loads the quadrotor plant, the attitude reference and a
 * controller FMU (each extracted into a folder) through the FMI C API and runs the closed loop,
 * as any non-Python tool would. Python FMUs built with pythonfmu need one extra step on Linux: the
 * FMU binary does not link libpython, so the host loads libpython3.x.so with RTLD_GLOBAL first.
 *
 *   host --libpython /path/libpython3.11.so PLANT_DIR REFERENCE_DIR CONTROLLER_DIR STOP STEP OUT.csv
 *
 * Environment the embedded interpreter needs: PYTHONHOME (the prefix of the Python that libpython
 * belongs to) and PYTHONPATH (the site-packages that holds pythonfmu).
 *
 * Wiring: every input is connected to the output of the same name of another FMU (the project's
 * public interface: plant roll..r and reference *_ref* -> controller, controller tau_* -> plant); the
 * controllers' optional inputs tau_applied_* (read only with tau_source = 1) stay at their start value.
 * Ordering: Gauss-Seidel controller -> plant -> reference at t_k = k * STEP, the same as quadcosim's
 * master: the controller reads Theta_k and Theta_d(t_k) and publishes tau_k, the plant holds tau_k
 * over [t_k, t_k + h]. Row k of OUT.csv is taken right before the plant steps (plant and reference
 * at t_k, the torque the plant holds, and the plant's G1_true re-read after the torque is set).
 *
 * Build: gcc -std=c99 -O2 -Wall -Wextra -I<fmpy>/c-code host.c -o host -ldl
 */
#define _XOPEN_SOURCE 700 /* realpath */
#include <dlfcn.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define MAX_VARS 256
#define N_FMUS 3

typedef struct {
    char name[128];
    fmi2ValueReference vr;
    char causality[16];
    int is_real;
} Var;

typedef struct {
    const char *role;
    char dir[PATH_MAX];
    char model_identifier[128];
    char guid[128];
    Var vars[MAX_VARS];
    int n_vars;
    void *lib;
    fmi2Component comp;
    fmi2CallbackFunctions callbacks;
    /* outputs: indices into vars and their offsets in the global output vector */
    int out_idx[MAX_VARS];
    fmi2ValueReference out_vr[MAX_VARS];
    int n_out;
    int out_offset;
    /* inputs: value references and source positions in the global output vector */
    fmi2ValueReference in_vr[MAX_VARS];
    int in_src[MAX_VARS];
    fmi2Real in_val[MAX_VARS];
    int n_in;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Fmu;

static void die(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "host: ");
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\n");
    va_end(ap);
    exit(1);
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "[%d] %s (%s): ", (int)status, instance ? instance : "?", category ? category : "");
    vfprintf(stderr, message, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

static char *read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) die("cannot open %s", path);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    if (!buf || fread(buf, 1, (size_t)n, f) != (size_t)n) die("cannot read %s", path);
    buf[n] = '\0';
    fclose(f);
    return buf;
}

/* Copy the value of attribute `attr` of the XML start tag [tag, end) into out; 0 if absent. */
static int attribute(const char *tag, const char *end, const char *attr, char *out, size_t size)
{
    char key[64];
    snprintf(key, sizeof key, " %s=\"", attr);
    const char *p = tag;
    while ((p = strstr(p, key)) != NULL && p < end) {
        p += strlen(key);
        const char *q = strchr(p, '"');
        if (!q || q > end) return 0;
        size_t n = (size_t)(q - p);
        if (n >= size) n = size - 1;
        memcpy(out, p, n);
        out[n] = '\0';
        return 1;
    }
    return 0;
}

static void read_model_description(Fmu *f)
{
    char path[PATH_MAX + 32];
    snprintf(path, sizeof path, "%s/modelDescription.xml", f->dir);
    char *xml = read_file(path);
    const char *root = strstr(xml, "<fmiModelDescription");
    const char *cs = strstr(xml, "<CoSimulation");
    if (!root || !cs) die("%s: not an FMI 2.0 Co-Simulation modelDescription", path);
    if (!attribute(root, strchr(root, '>'), "guid", f->guid, sizeof f->guid)) die("%s: no guid", path);
    if (!attribute(cs, strchr(cs, '>'), "modelIdentifier", f->model_identifier, sizeof f->model_identifier))
        die("%s: no modelIdentifier", path);
    const char *p = xml;
    while ((p = strstr(p, "<ScalarVariable")) != NULL) {
        const char *end = strchr(p, '>');
        const char *close = strstr(p, "</ScalarVariable>");
        if (!end || !close) die("%s: malformed ScalarVariable", path);
        if (f->n_vars == MAX_VARS) die("%s: more than %d variables", path, MAX_VARS);
        Var *v = &f->vars[f->n_vars++];
        char vr[32];
        if (!attribute(p, end, "name", v->name, sizeof v->name) || !attribute(p, end, "valueReference", vr, sizeof vr))
            die("%s: ScalarVariable without name or valueReference", path);
        v->vr = (fmi2ValueReference)strtoul(vr, NULL, 10);
        if (!attribute(p, end, "causality", v->causality, sizeof v->causality)) strcpy(v->causality, "local");
        const char *real = strstr(end, "<Real");
        v->is_real = real != NULL && real < close;
        p = close;
    }
    free(xml);
}

static void *symbol(Fmu *f, const char *name)
{
    void *s = dlsym(f->lib, name);
    if (!s) die("%s: %s not exported: %s", f->model_identifier, name, dlerror());
    return s;
}

static void load(Fmu *f)
{
    char so[PATH_MAX + 200];
    snprintf(so, sizeof so, "%s/binaries/linux64/%s.so", f->dir, f->model_identifier);
    f->lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) die("dlopen %s: %s", so, dlerror());
    f->instantiate = (fmi2InstantiateTYPE *)symbol(f, "fmi2Instantiate");
    f->setup_experiment = (fmi2SetupExperimentTYPE *)symbol(f, "fmi2SetupExperiment");
    f->enter_init = (fmi2EnterInitializationModeTYPE *)symbol(f, "fmi2EnterInitializationMode");
    f->exit_init = (fmi2ExitInitializationModeTYPE *)symbol(f, "fmi2ExitInitializationMode");
    f->set_real = (fmi2SetRealTYPE *)symbol(f, "fmi2SetReal");
    f->get_real = (fmi2GetRealTYPE *)symbol(f, "fmi2GetReal");
    f->do_step = (fmi2DoStepTYPE *)symbol(f, "fmi2DoStep");
    f->terminate = (fmi2TerminateTYPE *)symbol(f, "fmi2Terminate");
    f->free_instance = (fmi2FreeInstanceTYPE *)symbol(f, "fmi2FreeInstance");
}

static void check(Fmu *f, fmi2Status st, const char *call, double t)
{
    if (st > fmi2Warning) die("%s (%s): %s returned status %d at t = %g s", f->role, f->model_identifier, call, (int)st, t);
}

int main(int argc, char **argv)
{
    if (argc != 9 || strcmp(argv[1], "--libpython") != 0) {
        fprintf(stderr, "usage: %s --libpython LIBPYTHON.so PLANT_DIR REFERENCE_DIR CONTROLLER_DIR STOP STEP OUT.csv\n", argv[0]);
        return 2;
    }
    /* pythonfmu's binary calls the CPython C API without linking libpython: make its symbols global first. */
    if (!dlopen(argv[2], RTLD_NOW | RTLD_GLOBAL)) die("dlopen %s: %s", argv[2], dlerror());

    Fmu *fmus = calloc(N_FMUS, sizeof(Fmu));
    if (!fmus) die("out of memory");
    const char *roles[N_FMUS] = {"plant", "reference", "controller"};
    const int order[N_FMUS] = {2, 0, 1}; /* Gauss-Seidel: controller, plant, reference */
    const double stop = atof(argv[6]), h = atof(argv[7]);
    const long n = (long)(stop / h + 0.5);

    int n_out = 0;
    for (int i = 0; i < N_FMUS; i++) {
        Fmu *f = &fmus[i];
        f->role = roles[i];
        if (!realpath(argv[3 + i], f->dir)) die("no folder %s", argv[3 + i]);
        read_model_description(f);
        load(f);
        f->out_offset = n_out;
        for (int j = 0; j < f->n_vars; j++)
            if (f->vars[j].is_real && strcmp(f->vars[j].causality, "output") == 0) {
                f->out_idx[f->n_out] = j;
                f->out_vr[f->n_out++] = f->vars[j].vr;
            }
        n_out += f->n_out;
    }
    fmi2Real *cur = calloc((size_t)n_out, sizeof(fmi2Real));
    if (!cur) die("out of memory");

    /* Wire every input to the one output of the same name in another FMU. */
    for (int i = 0; i < N_FMUS; i++) {
        Fmu *f = &fmus[i];
        for (int j = 0; j < f->n_vars; j++) {
            if (strcmp(f->vars[j].causality, "input") != 0) continue;
            int src = -1;
            for (int o = 0; o < N_FMUS; o++) {
                if (o == i) continue;
                for (int m = 0; m < fmus[o].n_out; m++)
                    if (strcmp(fmus[o].vars[fmus[o].out_idx[m]].name, f->vars[j].name) == 0) {
                        if (src >= 0) die("input %s.%s has two sources", f->role, f->vars[j].name);
                        src = fmus[o].out_offset + m;
                    }
            }
            if (src < 0 && strncmp(f->vars[j].name, "tau_applied_", 12) == 0) continue; /* optional */
            if (src < 0) die("input %s.%s has no source", f->role, f->vars[j].name);
            f->in_vr[f->n_in] = f->vars[j].vr;
            f->in_src[f->n_in++] = src;
        }
    }

    for (int i = 0; i < N_FMUS; i++) {
        Fmu *f = &fmus[i];
        char uri[PATH_MAX + 32];
        snprintf(uri, sizeof uri, "file://%s/resources", f->dir);
        f->callbacks.logger = logger;
        f->callbacks.allocateMemory = calloc;
        f->callbacks.freeMemory = free;
        f->comp = f->instantiate(f->role, fmi2CoSimulation, f->guid, uri, &f->callbacks, fmi2False, fmi2True);
        if (!f->comp) die("fmi2Instantiate failed for %s (%s)", f->role, f->model_identifier);
        check(f, f->setup_experiment(f->comp, fmi2False, 0.0, 0.0, fmi2True, stop), "fmi2SetupExperiment", 0.0);
        check(f, f->enter_init(f->comp), "fmi2EnterInitializationMode", 0.0);
        check(f, f->exit_init(f->comp), "fmi2ExitInitializationMode", 0.0);
    }
    for (int i = 0; i < N_FMUS; i++)
        check(&fmus[i], fmus[i].get_real(fmus[i].comp, fmus[i].out_vr, (size_t)fmus[i].n_out, cur + fmus[i].out_offset),
              "fmi2GetReal", 0.0);

    FILE *out = fopen(argv[8], "w");
    if (!out) die("cannot write %s", argv[8]);
    fprintf(out, "time");
    for (int i = 0; i < N_FMUS; i++)
        for (int m = 0; m < fmus[i].n_out; m++) fprintf(out, ",%s.%s", fmus[i].role, fmus[i].vars[fmus[i].out_idx[m]].name);
    fprintf(out, "\n");

    for (long k = 0; k < n; k++) {
        const double t = 0.0 + (double)k * h;
        for (int s = 0; s < N_FMUS; s++) {
            Fmu *f = &fmus[order[s]];
            if (f->n_in) {
                for (int j = 0; j < f->n_in; j++) f->in_val[j] = cur[f->in_src[j]];
                check(f, f->set_real(f->comp, f->in_vr, (size_t)f->n_in, f->in_val), "fmi2SetReal", t);
            }
            if (strcmp(f->role, "plant") == 0) {
                /* G1_true depends directly on the torque just set: re-read before recording the row. */
                check(f, f->get_real(f->comp, f->out_vr, (size_t)f->n_out, cur + f->out_offset), "fmi2GetReal", t);
                fprintf(out, "%.17g", t);
                for (int m = 0; m < n_out; m++) fprintf(out, ",%.17g", cur[m]);
                fprintf(out, "\n");
            }
            check(f, f->do_step(f->comp, t, h, fmi2True), "fmi2DoStep", t);
            check(f, f->get_real(f->comp, f->out_vr, (size_t)f->n_out, cur + f->out_offset), "fmi2GetReal", t);
        }
    }
    if (fclose(out) != 0) die("cannot finish %s", argv[8]);

    for (int i = 0; i < N_FMUS; i++) {
        fmus[i].terminate(fmus[i].comp);
        fmus[i].free_instance(fmus[i].comp);
    }
    /* The first FMU library loaded initialised Python and finalises it when unloaded: unload it last. */
    for (int i = N_FMUS - 1; i >= 0; i--) dlclose(fmus[i].lib);
    free(cur);
    free(fmus);
    fprintf(stderr, "host: %ld steps of %g s, %d outputs recorded in %s\n", n, h, n_out, argv[8]);
    return 0;
}
