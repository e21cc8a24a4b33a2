/* qc_fw_io.h: the byte channel of the test firmware (qc_fw_main.c) to the host: semihosting on Cortex-M
 * (qc_fw_io_semihost.c), stdin and stdout on Linux (qc_fw_io_posix.c). Not part of the controllers. */
#ifndef QC_FW_IO_H
#define QC_FW_IO_H

#include <stddef.h>

/* Open the channel; 0 on success. */
int qc_io_open(void);
/* Read exactly n bytes; 0 on success, -1 when the host closed the channel. */
int qc_io_read(void *buf, size_t n);
/* Write exactly n bytes; 0 on success. */
int qc_io_write(const void *buf, size_t n);
/* End the program (the emulator) with this status. */
void qc_io_exit(int status);
/* Bytes of stack used so far (the deepest point since start-up; 0 where not measured). */
size_t qc_io_stack_used(void);

#endif
