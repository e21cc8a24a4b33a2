/* qc_fw_probe.h: marks around the code whose instructions are counted (qc_fw_probe.c). */
#ifndef QC_FW_PROBE_H
#define QC_FW_PROBE_H

void qc_probe_begin(void);
void qc_probe_end(void);

#endif
