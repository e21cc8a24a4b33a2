/* qc_spec.c: parameters against their specifications, with the texts of plant_models/multirotor.py's range_problem
 * and of the realistic loop's validate() methods. */
#include "qc_spec.h"

#include <math.h>
#include <string.h>

#include "qc_fmt.h"

double qc_spec_value(const qc_field_spec *f, const void *params)
{
    double v;
    memcpy(&v, (const char *)params + f->offset, sizeof v);
    return v;
}

int qc_spec_range(const qc_field_spec *f, double value, qc_msg *err)
{
    char a[QC_REPR_LEN], b[QC_REPR_LEN];
    qc_type type = f->integer ? QC_INTEGER : QC_REAL;
    qc_repr_value(value, isfinite(value) ? type : QC_REAL, a);
    if (!isfinite(value))
        return qc_fail(err, "%s = %s: must be finite", f->name, a);
    if (f->has_lo && value < f->lo) {
        qc_repr_value(f->lo, type, b);
        return qc_fail(err, "%s = %s %s: must be >= %s", f->name, a, f->unit, b);
    }
    if (f->has_hi && value > f->hi) {
        qc_repr_value(f->hi, type, b);
        return qc_fail(err, "%s = %s %s: must be <= %s", f->name, a, f->unit, b);
    }
    return QC_OK;
}

int qc_spec_ranges(const qc_field_spec *table, size_t n, const void *params, qc_msg *err)
{
    for (size_t i = 0; i < n; i++)
        if (qc_spec_range(&table[i], qc_spec_value(&table[i], params), err) != QC_OK)
            return QC_FAIL;
    return QC_OK;
}

int qc_spec_integer(const char *name, double value, qc_msg *err)
{
    char a[QC_REPR_LEN];
    if (value == floor(value))
        return QC_OK;
    qc_repr(value, a);
    return qc_fail(err, "%s = %s: must be an integer", name, a);
}
