/*
 * The compiled loop of `quadcosim bench` (native_compiled_rtf): the same fixed-step Gauss-Seidel
 * closed loop as quadcosim's master (quadcosim/cosim/master.py), over native FMI 2.0 FMUs, in C with
 * no interpreter: per step and FMU fmi2SetReal of its inputs, fmi2DoStep, fmi2GetReal of its outputs;
 * every output of every FMU recorded at every step into one preallocated array (as the master does).
 *
 *   loop PLAN OUT.bin
 *
 * PLAN (written by quadcosim/bench/bench.py, one item per line, whitespace separated):
 *   steps N  step H  start T0  outputs M  fmus F
 *   then per FMU, in the ordering's call order:
 *   fmu LIBRARY GUID RESOURCE_URI INSTANCE_NAME first_output n_outputs is_plant
 *   outvr VR ... (n_outputs value references; their values go to cur[first_output ...])
 *   inputs K  (then K pairs: VR SOURCE_INDEX into cur)
 *   params P  (then P pairs: VR VALUE, Real parameters set in initialization mode)
 * OUT.bin: N rows of M doubles (row k taken as in the master: after the plant's inputs are set and its
 * direct-feedthrough outputs re-read, before it steps). stdout: "loop_s SECONDS total_s SECONDS loop_cpu_s SECONDS"
 * (the loop's wall time, the program's, and the CPU time of the loop: steadier on a shared machine).
 *
 * Build: gcc -std=c99 -O2 -I<fmpy>/c-code loop.c -o loop -ldl
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"

typedef struct {
    char lib_path[4096], guid[128], resources[4096], name[128];
    void *lib;
    fmi2Component comp;
    fmi2CallbackFunctions callbacks;
    int first, n_out, is_plant, n_in, n_par;
    fmi2ValueReference *out_vr, *in_vr, *par_vr;
    int *in_src;
    fmi2Real *in_val, *par_val;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
} Fmu;

static void die(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "loop: ");
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\n");
    va_end(ap);
    exit(1);
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category, fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%d] %s (%s): %s\n", (int)status, name ? name : "?", category ? category : "?", message ? message : "");
}

static void *sym(Fmu *f, const char *name)
{
    void *p = dlsym(f->lib, name);
    if (!p) die("%s: no symbol %s", f->lib_path, name);
    return p;
}

static void expect(FILE *in, const char *word)
{
    char got[64];
    if (fscanf(in, "%63s", got) != 1 || strcmp(got, word) != 0) die("plan: expected '%s'", word);
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void ok(Fmu *f, fmi2Status s, const char *call, double t)
{
    if (s > fmi2Warning) die("%s: %s returned %d at t = %g", f->name, call, (int)s, t);
}

int main(int argc, char **argv)
{
    if (argc != 3) die("usage: loop PLAN OUT.bin");
    const double t_begin = now();
    FILE *in = fopen(argv[1], "r");
    if (!in) die("cannot read %s", argv[1]);
    long n;
    double h, t0;
    int m, nf;
    expect(in, "steps");
    if (fscanf(in, "%ld", &n) != 1) die("plan: steps");
    expect(in, "step");
    if (fscanf(in, "%lf", &h) != 1) die("plan: step");
    expect(in, "start");
    if (fscanf(in, "%lf", &t0) != 1) die("plan: start");
    expect(in, "outputs");
    if (fscanf(in, "%d", &m) != 1) die("plan: outputs");
    expect(in, "fmus");
    if (fscanf(in, "%d", &nf) != 1 || nf < 1) die("plan: fmus");
    Fmu *fmus = calloc((size_t)nf, sizeof(Fmu));
    double *cur = calloc((size_t)m, sizeof(double));
    double *rec = malloc((size_t)n * (size_t)m * sizeof(double));
    if (!fmus || !cur || !rec) die("out of memory");
    for (int i = 0; i < nf; i++) {
        Fmu *f = &fmus[i];
        expect(in, "fmu");
        if (fscanf(in, "%4095s %127s %4095s %127s %d %d %d", f->lib_path, f->guid, f->resources, f->name, &f->first, &f->n_out,
                   &f->is_plant) != 7)
            die("plan: fmu %d", i);
        f->out_vr = calloc((size_t)f->n_out + 1, sizeof(fmi2ValueReference));
        expect(in, "outvr");
        for (int j = 0; j < f->n_out; j++)
            if (fscanf(in, "%u", &f->out_vr[j]) != 1) die("plan: outvr of %s", f->name);
        expect(in, "inputs");
        if (fscanf(in, "%d", &f->n_in) != 1) die("plan: inputs of %s", f->name);
        f->in_vr = calloc((size_t)f->n_in + 1, sizeof(fmi2ValueReference));
        f->in_src = calloc((size_t)f->n_in + 1, sizeof(int));
        f->in_val = calloc((size_t)f->n_in + 1, sizeof(fmi2Real));
        for (int j = 0; j < f->n_in; j++)
            if (fscanf(in, "%u %d", &f->in_vr[j], &f->in_src[j]) != 2) die("plan: input of %s", f->name);
        expect(in, "params");
        if (fscanf(in, "%d", &f->n_par) != 1) die("plan: params of %s", f->name);
        f->par_vr = calloc((size_t)f->n_par + 1, sizeof(fmi2ValueReference));
        f->par_val = calloc((size_t)f->n_par + 1, sizeof(fmi2Real));
        for (int j = 0; j < f->n_par; j++)
            if (fscanf(in, "%u %lf", &f->par_vr[j], &f->par_val[j]) != 2) die("plan: parameter of %s", f->name);
    }
    fclose(in);
    for (int i = 0; i < nf; i++) {
        Fmu *f = &fmus[i];
        f->lib = dlopen(f->lib_path, RTLD_NOW | RTLD_LOCAL);
        if (!f->lib) die("dlopen %s: %s", f->lib_path, dlerror());
        fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)sym(f, "fmi2Instantiate");
        f->set_real = (fmi2SetRealTYPE *)sym(f, "fmi2SetReal");
        f->get_real = (fmi2GetRealTYPE *)sym(f, "fmi2GetReal");
        f->do_step = (fmi2DoStepTYPE *)sym(f, "fmi2DoStep");
        f->callbacks.logger = logger;
        f->callbacks.allocateMemory = calloc;
        f->callbacks.freeMemory = free;
        f->comp = instantiate(f->name, fmi2CoSimulation, f->guid, f->resources, &f->callbacks, fmi2False, fmi2False);
        if (!f->comp) die("%s: fmi2Instantiate failed", f->name);
        const double stop = t0 + (double)n * h;
        ok(f, ((fmi2SetupExperimentTYPE *)sym(f, "fmi2SetupExperiment"))(f->comp, fmi2False, 0.0, t0, fmi2True, stop),
           "fmi2SetupExperiment", t0);
        ok(f, ((fmi2EnterInitializationModeTYPE *)sym(f, "fmi2EnterInitializationMode"))(f->comp), "fmi2EnterInitializationMode", t0);
        if (f->n_par) ok(f, f->set_real(f->comp, f->par_vr, (size_t)f->n_par, f->par_val), "fmi2SetReal", t0);
        ok(f, ((fmi2ExitInitializationModeTYPE *)sym(f, "fmi2ExitInitializationMode"))(f->comp), "fmi2ExitInitializationMode", t0);
    }
    for (int i = 0; i < nf; i++) ok(&fmus[i], fmus[i].get_real(fmus[i].comp, fmus[i].out_vr, (size_t)fmus[i].n_out, cur + fmus[i].first), "fmi2GetReal", t0);

    const double t_loop = now(), c_loop = cpu_now();
    for (long k = 0; k < n; k++) {
        const double t = t0 + (double)k * h;
        for (int s = 0; s < nf; s++) {
            Fmu *f = &fmus[s];
            if (f->n_in) {
                for (int j = 0; j < f->n_in; j++) f->in_val[j] = cur[f->in_src[j]];
                ok(f, f->set_real(f->comp, f->in_vr, (size_t)f->n_in, f->in_val), "fmi2SetReal", t);
            }
            if (f->is_plant) { /* direct-feedthrough outputs (G1_true) re-read after the torque is set: the row */
                ok(f, f->get_real(f->comp, f->out_vr, (size_t)f->n_out, cur + f->first), "fmi2GetReal", t);
                memcpy(rec + (size_t)k * (size_t)m, cur, (size_t)m * sizeof(double));
            }
            ok(f, f->do_step(f->comp, t, h, fmi2True), "fmi2DoStep", t);
            ok(f, f->get_real(f->comp, f->out_vr, (size_t)f->n_out, cur + f->first), "fmi2GetReal", t);
        }
    }
    const double loop_s = now() - t_loop, loop_cpu_s = cpu_now() - c_loop;
    for (int i = 0; i < nf; i++) {
        ((fmi2TerminateTYPE *)sym(&fmus[i], "fmi2Terminate"))(fmus[i].comp);
        ((fmi2FreeInstanceTYPE *)sym(&fmus[i], "fmi2FreeInstance"))(fmus[i].comp);
    }
    FILE *out = fopen(argv[2], "wb");
    if (!out || fwrite(rec, sizeof(double), (size_t)n * (size_t)m, out) != (size_t)n * (size_t)m || fclose(out) != 0)
        die("cannot write %s", argv[2]);
    printf("loop_s %.9f total_s %.9f loop_cpu_s %.9f\n", loop_s, now() - t_begin, loop_cpu_s);
    return 0;
}
