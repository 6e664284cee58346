# Stack high-water of the replayed scans, measured by painting (gdb's Python API, no code in
# the firmware). Used by scripts/budgets.sh:
#   gdb-multiarch -batch -x scripts/stack-highwater.gdb.py ELF   (QEMU waiting with -s -S)
# At selftest's stack_mark_begin it paints the free stack below the current SP with 0xA5,
# lets every vector replay, and at stack_mark_end finds the lowest overwritten byte.
import os

import gdb

PAINT = 0xA5
GUARD = 64  # bytes kept clear below SP at the mark (the mark's own frame and red zone)

gdb.execute("set pagination off")
gdb.execute("set confirm off")
gdb.execute("set language c")
gdb.execute("target remote :" + os.environ.get("SRP_GDB_PORT", "1234"))
inf = gdb.selected_inferior()

def sym_addr(name):
    return int(gdb.parse_and_eval("(unsigned int)&" + name))


def break_at(rust_path):
    # Rust paths need the Rust language for lookup; expressions above need C.
    gdb.execute("set language rust")
    gdb.execute("break " + rust_path)
    gdb.execute("set language c")

bottom = sym_addr("__sheap")
top = sym_addr("_stack_start")

break_at("selftest::target::stack_mark_begin")
break_at("selftest::target::stack_mark_end")
gdb.execute("continue")
sp_begin = int(gdb.parse_and_eval("(unsigned int)$sp"))
paint_end = sp_begin - GUARD
inf.write_memory(bottom, bytes([PAINT]) * (paint_end - bottom))
gdb.execute("continue")
mem = bytes(inf.read_memory(bottom, paint_end - bottom))
lowest = paint_end
for i, b in enumerate(mem):
    if b != PAINT:
        lowest = bottom + i
        break
scan_bytes = sp_begin - lowest
total_bytes = top - lowest
print("STACK sp_begin=0x%08x lowest=0x%08x scan_bytes=%d total_bytes=%d free_below=%d"
      % (sp_begin, lowest, scan_bytes, total_bytes, lowest - bottom))
gdb.execute("kill")
