/* MPS2 AN386 (Cortex-M4): 4 MiB of code SRAM at 0, 4 MiB of data SRAM at 0x20000000. The
   firmware's budget (64 KiB of flash, 16 KiB of RAM with the stack) is checked on the image
   and the measured stack by the host's tests; the instruction-counting bench, which carries
   f64 as well, needs more. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
