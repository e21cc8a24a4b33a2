/* qc_spec.h: a parameter against its specification (plant_models/multirotor.py's range_problem): finite, then its min,
 * then its max, with the Python text. The realistic loop's cores validate their parameter structs from a table of
 * these, one per field in declaration order. */
#ifndef QC_SPEC_H
#define QC_SPEC_H

#include <stddef.h>

#include "qc_model.h"

typedef struct {
    const char *name;
    const char *unit;
    size_t offset; /* offsetof the field's double in the parameter struct */
    int has_lo, has_hi, integer;
    double lo, hi;
} qc_field_spec;

/* range_problem(f, value): QC_OK, or QC_FAIL with "<name> = <repr>: must be finite", "... <unit>: must be >= <lo>" or
 * "... <unit>: must be <= <hi>" (an Integer field's values print as ints). */
int qc_spec_range(const qc_field_spec *f, double value, qc_msg *err);
/* Every field of `params` (a struct of doubles) in table order; the first problem. */
int qc_spec_ranges(const qc_field_spec *table, size_t n, const void *params, qc_msg *err);
/* The field's value in `params`. */
double qc_spec_value(const qc_field_spec *f, const void *params);
/* "<name> = <repr>: must be an integer" when value is not one. */
int qc_spec_integer(const char *name, double value, qc_msg *err);

#endif
