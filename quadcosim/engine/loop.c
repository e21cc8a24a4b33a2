/*
 * The compiled co-simulation loop: the fixed-step loop of quadcosim's master (quadcosim/cosim/master.py) in C, and
 * the one loop of the benchmark's native floor (quadcosim/perf/native_floor.py), which runs the same calls on the
 * models' hooks without FMI.
 *
 * The master builds, once per run, every call of a step as data: the calls before the row of step k is taken
 * and the calls after it (the ordering: Gauss-Seidel or Jacobi), each one of
 *
 *   QE_COPY   values[j] = cur[idx[j]], j < n        (an instance's inputs gathered into its input buffer)
 *   QE_SET2   fmi2SetReal(comp, vrs, n, values)      QE_SET3  fmi3SetFloat64(comp, vrs, n, values, n)
 *   QE_GET2   fmi2GetReal(comp, vrs, n, values)      QE_GET3  fmi3GetFloat64(comp, vrs, n, values, n)
 *   QE_STEP2  fmi2DoStep(comp, t, h, fmi2True)       QE_STEP3 fmi3DoStep(comp, t, h, fmi3True, &event, &terminate,
 *                                                                         &early, &last)
 *
 * with `values` pointing into the output vector `cur` (every Real output of every instance) or into an input
 * buffer. This file executes those calls, in that order, with the same arguments: the results are the Python
 * loop's bit for bit. Instantiation, initialization, logging and the text of every error stay in Python.
 *
 * The native floor's calls are the same list with each FMI call replaced by the model hook it stands for
 * (native/include/qc_model.h), `comp` a qe_model (the model, its core and its variables):
 *
 *   QE_MODEL_SET      v[vrs[j]] = values[j]                QE_MODEL_GET  values[j] = v[vrs[j]]
 *   QE_MODEL_REFRESH  refresh(core, v) if an input changed  QE_MODEL_STEP step(core, v, t, h) (its message kept)
 *
 * so that what the engine costs on top of the floor is the FMI layers and nothing else. (Built with QE_MODELS and the
 * project's native/include, which a checkout has; without them the model calls are unknown kinds.)
 *
 * A call of an instance that steps slower than the loop (multi-rate: a communication step of m loop steps) carries
 * period m and, for its step, its own step size: it is made at the steps k with k % m == 0 only, and its outputs
 * stay in `cur` in between (held). A call of period <= 1 is made at every step with the loop's h.
 *
 * Step k: t = t0 + k h; the calls before the row; the row (the recorded positions of cur, when k % every == 0);
 * the calls after it. A call returning more than fmi2Warning / fmi3Warning stops the loop at step k: the rows of
 * the steps before k are kept, row k is dropped, and `failed` names the call (its index) and `status` its status.
 * The loop also returns, between two steps, when *cancel is set or when the monotonic clock passes `yield_at`
 * (so the caller can handle Ctrl-C, deadlines and progress however slow the FMUs are).
 *
 * Built by quadcosim/engine/build.py with the flags of the native FMUs (no FMA contraction: t0 + k h rounds as
 * in Python), loaded by quadcosim/engine/compiled.py through ctypes; the GIL is released while it runs.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <string.h>
#include <time.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"
#if defined(QE_MODELS)
#include "qc_model.h"
#endif

#if defined(_WIN32)
#define QE_EXPORT __declspec(dllexport)
#else
#define QE_EXPORT __attribute__((visibility("default")))
#endif

enum {
    QE_COPY = 0,
    QE_SET2 = 1,
    QE_GET2 = 2,
    QE_STEP2 = 3,
    QE_SET3 = 4,
    QE_GET3 = 5,
    QE_STEP3 = 6,
    QE_MODEL_SET = 7,
    QE_MODEL_GET = 8,
    QE_MODEL_REFRESH = 9,
    QE_MODEL_STEP = 10
};

/* One call of a step; the layout is mirrored by quadcosim/engine/compiled.py (`Op`). */
typedef struct {
    int64_t kind;
    void *fn;              /* the FMI function (NULL for QE_COPY and the model calls) */
    void *comp;            /* the instance: an FMI instance, or a qe_model */
    const uint32_t *vrs;   /* set, get: the value references */
    const int64_t *idx;    /* copy: the positions in cur */
    double *values;        /* set: the values set; get: where the outputs go; copy: the destination */
    int64_t n;
    int64_t period;        /* made at the steps k with k % period == 0 only (a slower instance); <= 1: every step */
    double h;              /* step: its own step size (a slower instance); <= 0: the loop's h */
} qe_op;

#if defined(QE_MODELS)
/* One instance of a model called through its hooks (the native floor). Mirrored by `Model`. */
typedef struct {
    const qc_model *model;
    void *core;
    double *v;                /* every variable, by value reference */
    int64_t stale;            /* an input changed since `refresh` ran */
    char message[QC_MSG_LEN]; /* out: the message of the step that failed */
} qe_model;
#endif

/* One call of qe_run: what to run and where the rows go (in), how far it got (out). Mirrored by `Run`. */
typedef struct {
    const qe_op *ops;        /* n_before calls before the row, then n_after calls after it */
    int64_t n_before, n_after;
    double *cur;             /* the output vector */
    double t0, h;
    int64_t k, k_end;        /* in: the first step to run and the end (exclusive); out: the next step to run */
    const int64_t *cols;     /* the recorded positions of cur; NULL: all of cur, n_cols values */
    int64_t n_cols;
    int64_t every;           /* a row for every step k with k % every == 0 */
    double *rec_t, *rec;     /* where the rows go: rec_t[r] and rec[r * n_cols + c], r from `rows` on */
    int64_t rows;            /* in and out: the rows written so far into rec_t / rec */
    const volatile int32_t *cancel; /* non-zero: return before the next step */
    double yield_at;         /* return before the next step once the monotonic clock passes this (s); <= 0: never */
    int64_t failed;          /* out: the index in ops of the call that failed, -1 if none */
    int64_t status;          /* out: its status */
} qe_run;

static double monotonic_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#if defined(QE_MODELS)
/* A model hook call of the native floor: its status as an FMI status (0 OK, 3 Error). */
static int model_call(const qe_op *op, double t, double h)
{
    qe_model *m = (qe_model *)op->comp;
    switch (op->kind) {
    case QE_MODEL_SET:
        for (int64_t j = 0; j < op->n; j++) m->v[op->vrs[j]] = op->values[j];
        m->stale = 1;
        return 0;
    case QE_MODEL_GET:
        for (int64_t j = 0; j < op->n; j++) op->values[j] = m->v[op->vrs[j]];
        return 0;
    case QE_MODEL_REFRESH:
        if (m->stale && m->model->refresh != NULL) m->model->refresh(m->core, m->v);
        m->stale = 0;
        return 0;
    case QE_MODEL_STEP: {
        qc_msg err;
        err.text[0] = '\0';
        m->stale = 1;
        if (m->model->step(m->core, m->v, t, h, &err) == QC_OK) return 0;
        memcpy(m->message, err.text, QC_MSG_LEN);
        return 3;
    }
    default:
        return -1;
    }
}
#else
static int model_call(const qe_op *op, double t, double h)
{
    (void)op, (void)t, (void)h;
    return -1;
}
#endif

/* Run calls ops[0 .. n-1] of step k, time t, that are due at k; the index of the one that failed (status in
 * *status), or -1. */
static int64_t calls(const qe_op *ops, int64_t n, const double *cur, int64_t k, double t, double h_loop, int64_t *status)
{
    for (int64_t i = 0; i < n; i++) {
        const qe_op *op = &ops[i];
        int s = 0;
        if (op->period > 1 && k % op->period != 0) continue; /* a slower instance between its steps: outputs held */
        const double h = op->h > 0.0 ? op->h : h_loop;
        switch (op->kind) {
        case QE_COPY:
            for (int64_t j = 0; j < op->n; j++) op->values[j] = cur[op->idx[j]];
            continue;
        case QE_SET2:
            s = ((fmi2SetRealTYPE *)op->fn)((fmi2Component)op->comp, op->vrs, (size_t)op->n, op->values);
            break;
        case QE_GET2:
            s = ((fmi2GetRealTYPE *)op->fn)((fmi2Component)op->comp, op->vrs, (size_t)op->n, op->values);
            break;
        case QE_STEP2:
            s = ((fmi2DoStepTYPE *)op->fn)((fmi2Component)op->comp, t, h, fmi2True);
            break;
        case QE_SET3:
            s = ((fmi3SetFloat64TYPE *)op->fn)((fmi3Instance)op->comp, op->vrs, (size_t)op->n, op->values, (size_t)op->n);
            break;
        case QE_GET3:
            s = ((fmi3GetFloat64TYPE *)op->fn)((fmi3Instance)op->comp, op->vrs, (size_t)op->n, op->values, (size_t)op->n);
            break;
        case QE_STEP3: {
            fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
            fmi3Float64 last = 0.0;
            s = ((fmi3DoStepTYPE *)op->fn)((fmi3Instance)op->comp, t, h, fmi3True, &event, &terminate, &early, &last);
            break;
        }
        default:
            s = model_call(op, t, h);
            break;
        }
        if (s > 1 || s < 0) { /* fmi2Discard, fmi2Error, fmi2Fatal (fmi3 alike), an unknown kind; Warning goes on */
            *status = s;
            return i;
        }
    }
    return -1;
}

/* Run steps r->k .. r->k_end - 1 (or fewer: a failure, *cancel, the clock); 0 when stopped by a call, else 1. */
QE_EXPORT int qe_run_steps(qe_run *r)
{
    const qe_op *before = r->ops, *after = r->ops + r->n_before;
    double *cur = r->cur;
    const int64_t every = r->every > 0 ? r->every : 1;
    int64_t k = r->k, rows = r->rows;
    r->failed = -1;
    r->status = 0;
    for (; k < r->k_end; k++) {
        if (*r->cancel) break;
        if (r->yield_at > 0.0 && (k & 63) == 0 && k > r->k && monotonic_s() > r->yield_at) break;
        const double t = r->t0 + (double)k * r->h;
        int64_t bad = calls(before, r->n_before, cur, k, t, r->h, &r->status);
        if (bad >= 0) {
            r->failed = bad;
            break;
        }
        const int keep = k % every == 0;
        if (keep) {
            double *row = r->rec + rows * r->n_cols;
            r->rec_t[rows] = t;
            if (r->cols == NULL)
                memcpy(row, cur, (size_t)r->n_cols * sizeof(double));
            else
                for (int64_t c = 0; c < r->n_cols; c++) row[c] = cur[r->cols[c]];
        }
        bad = calls(after, r->n_after, cur, k, t, r->h, &r->status);
        if (bad >= 0) {
            r->failed = r->n_before + bad;
            break; /* row k (written or not) is not counted */
        }
        rows += keep;
    }
    r->k = k;
    r->rows = rows;
    return r->failed < 0;
}

#if defined(QE_MODELS)
/* ---- the native floor's instances: a model's variables and core, as the FMI layer's initialization makes them */

/* The number of variables and the core's size of model m. */
QE_EXPORT int64_t qe_model_vars(const qc_model *m) { return (int64_t)m->n_vars; }

QE_EXPORT int64_t qe_model_core_size(const qc_model *m) { return (int64_t)m->core_size; }

/* The start values of every variable into v (the caller then writes its parameters). */
QE_EXPORT void qe_model_defaults(const qc_model *m, double *v)
{
    for (size_t i = 0; i < m->n_vars; i++) v[i] = m->vars[i].start;
}

/* init + publish into x (its model, core and v set by the caller), as the FMI layer's exit from initialization mode;
 * QC_OK, else the model's message in x->message. */
QE_EXPORT int qe_model_start(qe_model *x, double t0)
{
    qc_msg err;
    err.text[0] = '\0';
    memset(x->core, 0, x->model->core_size ? x->model->core_size : 1);
    int rc = x->model->init(x->core, x->v, t0, &err);
    if (rc != QC_OK) {
        memcpy(x->message, err.text, QC_MSG_LEN);
        return rc;
    }
    x->model->publish(x->core, x->v);
    x->stale = 1;
    return QC_OK;
}

/* sizeof(qc_model) and sizeof(qe_model) of the contract this loop was built with: compiled.py and the native floor
 * refuse a model library or a mirror of another layout. */
QE_EXPORT int64_t qe_model_layout(void) { return (int64_t)(1000 * sizeof(qc_model) + sizeof(qe_model)); }
#endif

/* The layout version of the structures above: compiled.py refuses a library whose layout it does not know. */
QE_EXPORT int64_t qe_layout(void) { return (int64_t)(1000 * sizeof(qe_op) + sizeof(qe_run)); }
