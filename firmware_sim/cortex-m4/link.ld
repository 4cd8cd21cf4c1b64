/* Memory of QEMU's mps2-an386 (AN386 FPGA image, Cortex-M4): ZBT SSRAM1 at 0x00000000 (4 MB) holds
   the vector table and the code ("flash" here), ZBT SSRAM2/3 at 0x20000000 (4 MB) is the RAM. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = 64K;  /* painted and measured by main.cpp; the heap (newlib, printf only) lies below */

ENTRY(reset_handler)

SECTIONS
{
  .text :
  {
    KEEP(*(.vectors))  /* must be at 0: initial SP, reset, exceptions */
    *(.text .text.*)
    KEEP(*(.init))
    KEEP(*(.fini))
  } > FLASH

  .rodata :
  {
    *(.rodata .rodata.*)
    . = ALIGN(4);
    __preinit_array_start = .;
    KEEP(*(.preinit_array))
    __preinit_array_end = .;
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
    __fini_array_start = .;
    KEEP(*(SORT(.fini_array.*)))
    KEEP(*(.fini_array))
    __fini_array_end = .;
  } > FLASH

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > FLASH

  /* Initialised data: stored in flash, copied to RAM by reset_handler. */
  .data : ALIGN(4)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(4)
  {
    __bss_start__ = .;
    *(.bss .bss.* COMMON)
    . = ALIGN(4);
    __bss_end__ = .;
  } > RAM

  end = ALIGN(8);  /* newlib's _sbrk starts the heap here and grows it toward the stack */

  __stack_top = ORIGIN(RAM) + LENGTH(RAM);
  __stack_limit = __stack_top - STACK_SIZE;
  ASSERT(end <= __stack_limit, "RAM overflow: .data + .bss reach the stack")
}
