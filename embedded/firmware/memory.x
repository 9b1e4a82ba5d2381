/* QEMU mps2-an386 (Cortex-M4F): 4 MiB SSRAM1 at 0 holds code and data, as a flash would;
   4 MiB SSRAM2/3 at 0x2000_0000 is the RAM (`info mtree` in the QEMU monitor). */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
