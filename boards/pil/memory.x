/* Memory map of QEMU's mps2-an386 (Arm MPS2 FPGA image AN386, Cortex-M4F), the PIL board.
 * FLASH: the 4 MiB SSRAM1 that QEMU loads the image into; 512K declared.
 * RAM:   the 4 MiB SSRAM2/3 at 0x2000_0000; 128K declared.
 * The firmware budget (budgets/budgets.txt) is much smaller: flash <= 48 KiB,
 * static RAM <= 8 KiB, stack <= 2 KiB, so the same image fits a small part. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 512K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
