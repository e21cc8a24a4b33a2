/* qc_fw_startup.c: start-up of the test firmware on the Cortex-M boards QEMU emulates (mps2-an500: Cortex-M7,
 * mps2-an386: Cortex-M4F): the vector table, .data and .bss, the FPU enabled, the stack painted (so that
 * qc_io_stack_used measures its deepest use), then main. Memory layout: qc_fw_mps2.ld. */
#include <stddef.h>
#include <stdint.h>

#include "qc_fw_io.h"

#define STACK_PAINT 0xC0DEF00Du

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _stack_bottom, _stack_top;
int main(void);

void qc_reset_handler(void);
void qc_fault_handler(void);

__attribute__((section(".vectors"), used)) static const uintptr_t vectors[16] = {
    (uintptr_t)&_stack_top,     (uintptr_t)qc_reset_handler, (uintptr_t)qc_fault_handler, (uintptr_t)qc_fault_handler,
    (uintptr_t)qc_fault_handler, (uintptr_t)qc_fault_handler, (uintptr_t)qc_fault_handler, 0,
    0,                          0,                          0,                          (uintptr_t)qc_fault_handler,
    (uintptr_t)qc_fault_handler, 0,                          (uintptr_t)qc_fault_handler, (uintptr_t)qc_fault_handler,
};

void qc_fault_handler(void)
{
    qc_io_exit(99); /* a fault ends the emulator with status 99: the host reports a crash, never a hang */
}

__attribute__((noreturn)) void qc_reset_handler(void)
{
    volatile uint32_t *cpacr = (volatile uint32_t *)0xE000ED88u;
    *cpacr |= 0xFu << 20; /* CP10 and CP11: full access to the FPU */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    for (uint32_t *s = &_sidata, *d = &_sdata; d < &_edata;)
        *d++ = *s++;
    for (uint32_t *d = &_sbss; d < &_ebss;)
        *d++ = 0;
    uint32_t *sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    for (uint32_t *d = &_stack_bottom; d < sp - 16;)
        *d++ = STACK_PAINT;
    qc_io_exit(main());
    for (;;) {
    }
}

size_t qc_io_stack_used(void)
{
    const uint32_t *d = &_stack_bottom;
    while (d < &_stack_top && *d == STACK_PAINT)
        d++;
    return (size_t)((const char *)&_stack_top - (const char *)d);
}
