/* qc_fw_probe.c: the two marks around a controller step that the instruction counter (qc_count_plugin.c) sees.
 * Their own file and noinline: each is a call the compiler cannot move or merge, and starts a translation block. */
#include "qc_fw_probe.h"

__attribute__((noinline)) void qc_probe_begin(void)
{
    __asm__ volatile("" ::: "memory");
}

__attribute__((noinline)) void qc_probe_end(void)
{
    __asm__ volatile("" ::: "memory");
}
