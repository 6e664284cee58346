/* STM32F405VG: 1 MiB flash at 0x0800_0000; SRAM1 (112K) and SRAM2 (16K) contiguous at
 * 0x2000_0000. The 64K core-coupled RAM at 0x1000_0000 is not used. QEMU's netduinoplus2
 * (STM32F405RG, the same die) has the same map. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
