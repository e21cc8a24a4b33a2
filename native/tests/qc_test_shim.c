/* qc_test_shim.c: plain functions over the models' hooks, for tests/test_native_core.py (ctypes).
 *
 * Built with every model source compiled under -DQC_MODEL=qc_model_<Model> and a generated
 * "qc_shim_models.h" holding one QC_SHIM_MODEL(<Model>) line per model. The caller owns the core
 * (shim_core_size bytes) and the variable array (shim_n_vars doubles).
 */
#include <string.h>

#include "qc_fmt.h"
#include "qc_model.h"
#include "qc_pymath.h"

#define QC_SHIM_MODEL(m) extern const qc_model qc_model_##m;
#include "qc_shim_models.h"
#undef QC_SHIM_MODEL

#define QC_SHIM_MODEL(m) &qc_model_##m,
static const qc_model *const MODELS[] = {
#include "qc_shim_models.h"
    NULL,
};
#undef QC_SHIM_MODEL

const qc_model *shim_model(const char *name)
{
    for (const qc_model *const *m = MODELS; *m != NULL; m++)
        if (strcmp((*m)->name, name) == 0)
            return *m;
    return NULL;
}

size_t shim_core_size(const qc_model *m) { return m->core_size; }
size_t shim_n_vars(const qc_model *m) { return m->n_vars; }
const char *shim_var_name(const qc_model *m, size_t i) { return m->vars[i].name; }
int shim_var_causality(const qc_model *m, size_t i) { return (int)m->vars[i].causality; }
double shim_var_start(const qc_model *m, size_t i) { return m->vars[i].start; }

/* The start values of every variable into v (what the layer does at instantiation). */
void shim_defaults(const qc_model *m, double *v)
{
    for (size_t i = 0; i < m->n_vars; i++)
        v[i] = m->vars[i].start;
}

int shim_init(const qc_model *m, void *core, const double *v, double t0, char *msg)
{
    qc_msg err = {{0}};
    int rc = m->init(core, v, t0, &err);
    memcpy(msg, err.text, QC_MSG_LEN);
    return rc;
}

/* -2: the model has no retune hook. */
int shim_retune(const qc_model *m, void *core, const double *v, char *msg)
{
    qc_msg err = {{0}};
    if (m->retune == NULL)
        return -2;
    int rc = m->retune(core, v, &err);
    memcpy(msg, err.text, QC_MSG_LEN);
    return rc;
}

void shim_publish(const qc_model *m, void *core, double *v) { m->publish(core, v); }

int shim_step(const qc_model *m, void *core, double *v, double t, double h, char *msg)
{
    qc_msg err = {{0}};
    int rc = m->step(core, v, t, h, &err);
    memcpy(msg, err.text, QC_MSG_LEN);
    return rc;
}

/* 0: the model has no refresh hook. */
int shim_refresh(const qc_model *m, void *core, double *v)
{
    if (m->refresh == NULL)
        return 0;
    m->refresh(core, v);
    return 1;
}

/* -2: the model has no refresh_checked hook. */
int shim_refresh_checked(const qc_model *m, void *core, double *v, double t, char *msg)
{
    qc_msg err = {{0}};
    if (m->refresh_checked == NULL)
        return -2;
    int rc = m->refresh_checked(core, v, t, &err);
    memcpy(msg, err.text, QC_MSG_LEN);
    return rc;
}

void shim_repr(double x, char *buf) { qc_repr(x, buf); }
void shim_fmt_g(double x, int precision, char *buf) { qc_fmt_g(x, precision, buf); }
void shim_repr_value(double x, int integer, char *buf) { qc_repr_value(x, integer ? QC_INTEGER : QC_REAL, buf); }

/* Python's x ** 2 as the cores compute it; *err: the qc_pymath.h error code (0: none). */
double shim_py_square(double x, int *err)
{
    *err = QC_PY_OK;
    return qc_py_square(x, err);
}
