#!/usr/bin/env python3
"""The README's budget table, written from budgets/budgets.txt (one source for the figures).

Usage: readme-budgets.py --write   rewrite the table between the budgets markers of README.md
       readme-budgets.py --check   exit 1 when the README's table differs from budgets.txt
"""
import re
import sys

root = __file__.rsplit("/scripts/", 1)[0]
text = open(f"{root}/budgets/budgets.txt").read()
fig = {}
for line in text.splitlines():
    if line.strip() and not line.startswith("#"):
        key, measured, target = line.split()
        fig[key] = (int(measured), None if target == "-" else int(target))
m = re.search(r"PIL board (\d+) \+ (\d+) B, STM32F4 board (\d+) \+ (\d+) B", text)
scans = re.search(r"over the (\d+) scans of the PIL pass", text)
replayed = re.search(r"over the (\d+) replayed scans", text)
if not (m and scans and replayed):
    sys.exit("readme-budgets: budgets.txt lacks the static RAM split or the PIL scan count")
pil_sec, pil_frame, f4_sec, f4_frame = (int(g) for g in m.groups())


def n(v):
    return f"{v:,}"


def b(key):
    return f"{n(fig[key][0])} B"


def t(key, kib=False):
    lim = fig[key][1]
    if lim is None:
        return "–"
    return f"≤ {n(lim)} B" + (f" ({lim / 1024:g} KiB)" if kib else "")


rows = [
    ("flash (`srdc`, PIL board)", b("flash_bytes"), t("flash_bytes", True)),
    (f"static RAM (`srdc`, PIL board: {n(pil_sec)} B sections + {n(pil_frame)} B state in "
     "`main`'s frame)", b("static_ram_bytes"), t("static_ram_bytes", True)),
    ("flash (`srdc`, STM32F4 board)", b("stm32f4_flash_bytes"), t("stm32f4_flash_bytes")),
    (f"static RAM (`srdc`, STM32F4 board: {n(f4_sec)} B sections + {n(f4_frame)} B in "
     "`main`'s frame)", b("stm32f4_static_ram_bytes"), t("stm32f4_static_ram_bytes")),
    (f"stack of a scan (`srdc` below its scan loop, PIL pass, {n(int(scans.group(1)))} scans)",
     b("stack_scan_bytes"), t("stack_scan_bytes", True)),
    (f"stack of `Controller::step` (self-test, {n(int(replayed.group(1)))} recorded scans)",
     b("stack_step_bytes"),
     t("stack_step_bytes")),
    ("stack at start-up (`srdc`, reset to scan loop, for information)",
     b("stack_startup_bytes"), "–"),
    ("instructions per `Controller::step`, max / mean (self-test)",
     f"{n(fig['instructions_per_scan_max'][0])} / {n(fig['instructions_per_scan_mean'][0])}",
     f"≤ {n(fig['instructions_per_scan_max'][1])} / –"),
    ("instructions per whole `Cabinet::scan`, max / mean (PIL pass)",
     f"{n(fig['pil_instructions_per_scan_max'][0])} / "
     f"{n(fig['pil_instructions_per_scan_mean'][0])}", "–"),
]
table = "| figure | measured | target |\n|---|---:|---:|\n" + "".join(
    f"| {a} | {m} | {t_} |\n" for a, m, t_ in rows)
begin, end = "<!-- budgets: written by scripts/readme-budgets.py -->\n", "<!-- budgets end -->\n"
readme_path = f"{root}/README.md"
readme = open(readme_path).read()
if begin not in readme or end not in readme:
    sys.exit("readme-budgets: README.md lacks the budgets markers")
head, rest = readme.split(begin, 1)
old, tail = rest.split(end, 1)
if sys.argv[1:] == ["--write"]:
    open(readme_path, "w").write(head + begin + table + end + tail)
elif sys.argv[1:] == ["--check"]:
    if old != table:
        sys.exit("readme-budgets: README.md's budget table differs from budgets/budgets.txt; "
                 "run scripts/readme-budgets.py --write")
else:
    sys.exit(__doc__)
