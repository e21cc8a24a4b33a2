/* qc_fw_io_posix.c: the test firmware's channel on Linux (aarch64 under qemu-aarch64, or the host): stdin, stdout. */
#define _POSIX_C_SOURCE 200809L
#include <stdlib.h>
#include <unistd.h>

#include "qc_fw_io.h"

int qc_io_open(void)
{
    return 0;
}

int qc_io_read(void *buf, size_t n)
{
    char *p = buf;
    while (n > 0) {
        ssize_t got = read(0, p, n);
        if (got <= 0)
            return -1;
        p += got;
        n -= (size_t)got;
    }
    return 0;
}

int qc_io_write(const void *buf, size_t n)
{
    const char *p = buf;
    while (n > 0) {
        ssize_t put = write(1, p, n);
        if (put <= 0)
            return -1;
        p += put;
        n -= (size_t)put;
    }
    return 0;
}

void qc_io_exit(int status)
{
    exit(status);
}

size_t qc_io_stack_used(void)
{
    return 0;
}
