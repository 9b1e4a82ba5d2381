/* QEMU mps2-an386 (Cortex-M4F), as embedded/firmware/memory.x: 4 MiB at 0 for code and
 * read-only data (the flash of a product), 4 MiB of RAM at 0x2000_0000; the stack at the
 * top of the RAM grows down towards .bss. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(reset)

SECTIONS
{
  .vectors : { KEEP(*(.vectors)) } > FLASH
  .text : { *(.text .text.*) } > FLASH
  .rodata : { *(.rodata .rodata.*) . = ALIGN(8); } > FLASH
  .ARM.exidx : { *(.ARM.exidx .ARM.exidx.*) } > FLASH
  .data : ALIGN(8) { _data = .; *(.data .data.*) . = ALIGN(8); _edata = .; } > RAM AT > FLASH
  _data_load = LOADADDR(.data);
  .bss (NOLOAD) : ALIGN(8) { _bss = .; *(.bss .bss.* COMMON) . = ALIGN(8); _ebss = .; } > RAM
  _stack_top = ORIGIN(RAM) + LENGTH(RAM);
  /DISCARD/ : { *(.ARM.attributes) *(.comment) }
}
