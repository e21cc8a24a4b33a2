/* qc_fw_mps2.ld: memory of QEMU's mps2-an500 and mps2-an386 (SSRAM1 at 0 as flash, SSRAM2/3 at 0x20000000 as
 * RAM), for the test firmware of the embedded build (qc_fw_startup.c). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 4M
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 4M
}
ENTRY(qc_reset_handler)
_stack_size = 0x8000;

SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    _sidata = LOADADDR(.data);
    .data : {
        . = ALIGN(4);
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH
    .bss (NOLOAD) : {
        . = ALIGN(4);
        _sbss = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM
    .stack (NOLOAD) : {
        . = ALIGN(8);
        _stack_bottom = .;
        . = . + _stack_size;
        _stack_top = .;
    } > RAM
    /* newlib's heap (sbrk) above the stack: only the build with messages uses it (printf of doubles allocates) */
    PROVIDE(end = _stack_top);
}
