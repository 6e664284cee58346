# Stack high-water mark of the self-test by painting, from gdb's Python API (no code in the
# image):  gdb-multiarch -batch -x scripts/stack-highwater.gdb.py ELF
# with QEMU waiting for gdb (-gdb tcp::PORT -S; SRP_GDB_PORT, default 1234). Used by
# scripts/budgets.sh. Free stack is painted with 0xA5; the lowest byte no longer 0xA5 after a
# run is the deepest the stack went (a push of the paint value itself could hide one word).
# It paints below the frame of `stack_mark_begin`, replays every vector and reads at
# `stack_mark_end`: the deepest stack of Controller::step below the replay loop.
# (`srdc` needs its PIL host to run, so the PIL board measures its own stack: boards/pil.)
import os

import gdb

PAINT = 0xA5
GUARD = 64  # bytes kept clear below SP at a mark (the mark's own frame)

gdb.execute("set pagination off")
gdb.execute("set confirm off")
gdb.execute("set language c")
gdb.execute("target remote :" + os.environ.get("SRP_GDB_PORT", "1234"))
inf = gdb.selected_inferior()


def sym_addr(name):
    return int(gdb.parse_and_eval("(unsigned int)&" + name))


def sp():
    return int(gdb.parse_and_eval("(unsigned int)$sp"))


def break_at(rust_path):
    # Rust paths resolve in the Rust language; the expressions here use C.
    gdb.execute("set language rust")
    gdb.execute("break " + rust_path)
    gdb.execute("set language c")
    return gdb.breakpoints()[-1]


def paint(end):
    inf.write_memory(BOTTOM, bytes([PAINT]) * (end - BOTTOM))


def lowest_touched(end):
    mem = bytes(inf.read_memory(BOTTOM, end - BOTTOM))
    for i, b in enumerate(mem):
        if b != PAINT:
            return BOTTOM + i
    return end


BOTTOM = sym_addr("__sheap")
TOP = sym_addr("_stack_start")

break_at("selftest::target::stack_mark_begin")
break_at("selftest::target::stack_mark_end")
gdb.execute("continue")
sp_begin = sp()
paint(sp_begin - GUARD)
gdb.execute("continue")
low = lowest_touched(sp_begin - GUARD)
print("STACK image=selftest scan_bytes=%d total_bytes=%d" % (sp_begin - low, TOP - low))
gdb.execute("kill")
