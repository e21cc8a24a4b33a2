/* Sequential column sums of pieces of a row-major block of doubles: the sums of the lean metrics
 * (quadcosim/cosim/metrics_lean.py), in the order numpy's add.accumulate adds them down the rows.
 *
 * out[p * cols + c] = x[e_p][c] + x[e_p + 1][c] + ... + x[e_{p+1} - 1][c], added one after the other from the first
 * row (edges e_0 < e_1 < ... < e_n, n pieces). The columns are independent, so a compiler may add several at once;
 * each column's order stays. Built with the engine's flags (no FMA contraction, no fast math).
 */
#include <stdint.h>

/* x[r * rs + c * cs] is row r, column c (strides in doubles: a row-major block, or the transpose of one). */
__attribute__((visibility("default"))) void qe_piece_sums(const double *x, int64_t cols, int64_t rs, int64_t cs,
                                                          const int64_t *edges, int64_t n_pieces, double *out)
{
    for (int64_t p = 0; p < n_pieces; p++) {
        double *s = out + p * cols;
        for (int64_t c = 0; c < cols; c++)
            s[c] = x[edges[p] * rs + c * cs];
        for (int64_t r = edges[p] + 1; r < edges[p + 1]; r++)
            for (int64_t c = 0; c < cols; c++)
                s[c] += x[r * rs + c * cs];
    }
}
