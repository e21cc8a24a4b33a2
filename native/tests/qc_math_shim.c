/* qc_math_shim.c: qc_math.c over arrays, for tests/test_portable_math.py, and the same as a program for
 * the runs on other platforms (wine, qemu-user).
 *
 * qc_math_map(f, x, y, out, n): out[i] = f(x[i]) (f = 0 sin, 1 cos, 2 exp, 4 log, 5 atan), pow(x[i], y[i]) (f = 3)
 * or atan2(x[i], y[i]) (f = 6).
 * As a program (compiled with -DQC_MATH_MAIN): `qc_math_shim IN OUT` reads from the file IN records of
 * one little-endian int32 f, one int32 n and n pairs (x, y) of doubles, and writes the n results of each
 * record to OUT as doubles, in the platform's byte order (every platform run is little-endian).
 */
#include <stddef.h>

#include "qc_math.h"

void qc_math_map(int f, const double *x, const double *y, double *out, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        switch (f) {
        case 0:
            out[i] = qc_sin(x[i]);
            break;
        case 1:
            out[i] = qc_cos(x[i]);
            break;
        case 2:
            out[i] = qc_exp(x[i]);
            break;
        case 4:
            out[i] = qc_log(x[i]);
            break;
        case 5:
            out[i] = qc_atan(x[i]);
            break;
        case 6:
            out[i] = qc_atan2(x[i], y[i]);
            break;
        default:
            out[i] = qc_pow(x[i], y[i]);
            break;
        }
    }
}

#ifdef QC_MATH_MAIN
#include <stdint.h>
#include <stdio.h>

int main(int argc, char **argv)
{
    FILE *in, *out;
    int32_t head[2];
    double xy[2], r;
    if (argc != 3 || (in = fopen(argv[1], "rb")) == NULL || (out = fopen(argv[2], "wb")) == NULL) {
        fprintf(stderr, "usage: qc_math_shim IN OUT (readable IN, writable OUT)\n");
        return 2;
    }
    while (fread(head, sizeof head, 1, in) == 1) {
        for (int32_t i = 0; i < head[1]; i++) {
            if (fread(xy, sizeof xy, 1, in) != 1) {
                fprintf(stderr, "qc_math_shim: %s ends inside a record\n", argv[1]);
                return 1;
            }
            qc_math_map(head[0], &xy[0], &xy[1], &r, 1);
            if (fwrite(&r, sizeof r, 1, out) != 1) {
                fprintf(stderr, "qc_math_shim: cannot write %s\n", argv[2]);
                return 1;
            }
        }
    }
    return fclose(out) == 0 ? 0 : 1;
}
#endif
