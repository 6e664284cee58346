#!/usr/bin/env python3
"""Where the self-test's scans spend their instructions: per-scan counts and attribution.

Runs the release `selftest` under QEMU with `-d in_asm,exec,nochain` (every translated block
and every execution of one), cuts the trace into scans (from the entry of
`Controller::step` to the next block of the replay loop in `main`) and counts the executed
instructions of each. Attribution maps each instruction to its source through the image's
line tables (`addr2line -i`: the innermost frame and the chain of inlined callers), so what
LTO inlined into `step` still shows by file and line.

Usage: scripts/scan-profile.py [--image ELF] [--top N] [--scan VECTOR:INDEX ...]
                               [--by func|line|file|chain] [--csv FILE]
  --top N      list the N costliest scans (default 10)
  --scan V:I   attribute scan I (0-based) of vector V (e.g. worst_case:224), or V:I-J for
               the mean of scans I..=J; repeatable; without it, the costliest scan
  --by         attribution key: innermost function (default), stage (the call made by
               `Controller::step` itself), file:line, file, or the whole inline chain
  --csv FILE   write every scan's count (vector,scan,instructions)

Counts are QEMU's executed instructions, the call into `step` and its return included: the
self-test's figures (and the budgets') within its meter's few instructions of overhead, now
that its calibration counts cortex_m::asm::delay(n) as the 2*(n + 1) instructions cortex-m
0.7.10 executes (before 2026-12-17 it assumed 2*(1 + n/2) and reported half). Needs
qemu-system-arm, arm-none-eabi-nm and arm-none-eabi-addr2line; the trace (~250 MB) goes to a
temporary file. Build first: scripts/cargo-target.sh build -p srdc --bins --release
"""
import argparse
import collections
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Replay order and lengths come from the self-test's own output ("<name>: N scans match").
QEMU = ["qemu-system-arm", "-cpu", "cortex-m4", "-machine", "mps2-an386", "-nographic",
        "-icount", "shift=5", "-semihosting-config", "enable=on,target=native"]


def symbol_range(image, name_re):
    out = subprocess.run(["arm-none-eabi-nm", "-C", "-S", image], check=True,
                         capture_output=True, text=True).stdout
    for line in out.splitlines():
        parts = line.split(None, 3)
        if len(parts) == 4 and re.fullmatch(name_re, parts[3]):
            start = int(parts[0], 16) & ~1
            return start, start + int(parts[1], 16)
    sys.exit(f"scan-profile: no symbol matching {name_re} in {image}")


def trace(image, log):
    run = subprocess.run(QEMU + ["-d", "in_asm,exec,nochain", "-D", log, "-kernel", image],
                         capture_output=True, text=True, timeout=600)
    if "selftest: PASS" not in run.stdout:
        sys.exit("scan-profile: the self-test did not pass:\n" + run.stdout)
    return [(m.group(1), int(m.group(2)))
            for m in re.finditer(r"selftest: (\w+): (\d+) scans match", run.stdout)]


def scans(log, step, main):
    """Per scan: Counter of executed instruction addresses."""
    blocks = {}  # block start -> instruction addresses (the latest translation)
    current = None
    result = []
    scan = None
    last = None  # (pc, scan before it, scan it counted in) of the last block logged
    with open(log, errors="replace") as f:
        for line in f:
            if line.startswith("0x"):
                if current is not None:
                    current.append(int(line[2:10], 16))
                continue
            if current:
                blocks[current[0]] = current
            current = None
            if line.startswith("IN:"):
                current = []
            elif line.startswith("Trace"):
                pc = int(line.split("[", 1)[1].split("/")[1], 16)
                before = scan
                if pc == step[0]:
                    scan = collections.Counter()
                    result.append(scan)
                elif scan is not None and main[0] <= pc < main[1]:
                    scan = None
                if scan is not None:
                    for a in blocks.get(pc, ()):
                        scan[a] += 1
                last = (pc, before, scan)
            elif line.startswith("Stopped execution of TB chain") and last is not None:
                # The block logged last did not run (icount): undo it.
                pc, before, counted = last
                if counted is not None:
                    if counted is not before:
                        result.pop()
                    else:
                        counted.subtract(blocks.get(pc, ()))
                scan = before
                last = None
    return result


def locate(image, addrs):
    """Address -> list of (function, file:line), innermost first."""
    addrs = sorted(addrs)
    out = subprocess.run(["arm-none-eabi-addr2line", "-i", "-f", "-C", "-a", "-e", image],
                         input="".join(f"{a:#x}\n" for a in addrs), check=True,
                         capture_output=True, text=True).stdout.splitlines()
    where, frames, i = {}, None, 0
    while i < len(out):
        line = out[i]
        if line.startswith("0x") and re.fullmatch(r"0x[0-9a-f]+", line):
            frames = []
            where[int(line, 16)] = frames
            i += 1
            continue
        func = re.sub(r"<[^<>]*>", "<>", line)
        while re.search(r"<[^<>]*<>[^<>]*>", func):
            func = re.sub(r"<[^<>]*<>[^<>]*>", "<>", func)
        loc = out[i + 1] if i + 1 < len(out) else "?"
        loc = re.sub(r"^.*/(firmware|srdc|boards)/", r"\1/", loc)
        loc = re.sub(r"^.*/(library|src)/(core|compiler_builtins|alloc)/", r"\2/", loc)
        loc = re.sub(r"^/.*/registry/src/[^/]+/", "", loc)
        loc = re.sub(r" \(discriminator \d+\)", "", loc)
        frames.append((func, loc))
        i += 2
    return where


def key_of(frames, by):
    if not frames:
        return "?"
    # The innermost frame of our own code, so that core's slice and integer helpers count
    # where they are used.
    own = [f for f in frames if f[1].startswith(("firmware/", "srdc/", "boards/"))]
    func, loc = (own or frames)[0]
    if by == "func":
        return func
    if by == "stage":
        # The frame called from `Controller::step` itself: the scan's step it belongs to.
        for k, f in enumerate(frames):
            if f[0].endswith("Controller::step"):
                return frames[k - 1][0] if k > 0 else f"step@{f[1]}"
        return frames[-1][0]
    if by == "line":
        return loc
    if by == "file":
        return loc.split(":")[0]
    return " < ".join(f"{f[0].split('::')[-1]}@{f[1]}" for f in frames)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--image", default=os.path.join(
        os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")),
        "thumbv7em-none-eabihf", "release", "selftest"))
    ap.add_argument("--top", type=int, default=10)
    ap.add_argument("--scan", action="append", default=[])
    ap.add_argument("--by", choices=["func", "stage", "line", "file", "chain"], default="func")
    ap.add_argument("--rows", type=int, default=40)
    ap.add_argument("--csv")
    args = ap.parse_args()

    step = symbol_range(args.image, r"firmware::controller::Controller::step")
    main_ = symbol_range(args.image, r"selftest::target::__cortex_m_rt_main")
    with tempfile.TemporaryDirectory() as tmp:
        log = os.path.join(tmp, "qemu.log")
        vectors = trace(args.image, log)
        per_scan = scans(log, step, main_)
    names = []
    for name, n in vectors:
        names += [(name, i) for i in range(n)]
    if len(names) != len(per_scan):
        sys.exit(f"scan-profile: {len(per_scan)} scans traced, {len(names)} replayed")
    totals = [sum(c.values()) for c in per_scan]

    if args.csv:
        with open(args.csv, "w") as f:
            f.write("vector,scan,instructions\n")
            for (name, i), t in zip(names, totals):
                f.write(f"{name},{i},{t}\n")
    for name, _ in vectors:
        ts = [t for (v, _), t in zip(names, totals) if v == name]
        print(f"{name}: max {max(ts)} mean {sum(ts) // len(ts)} over {len(ts)} scans")
    order = sorted(range(len(totals)), key=lambda k: -totals[k])
    print(f"costliest {args.top} scans:")
    for k in order[:args.top]:
        print(f"  {names[k][0]}:{names[k][1]}  {totals[k]}")

    wanted = []  # (label, scan indices)
    for s in args.scan:
        v, r = s.split(":")
        a, _, b = r.partition("-")
        wanted.append((s, [names.index((v, i)) for i in range(int(a), int(b or a) + 1)]))
    if not wanted:
        wanted = [(f"{names[order[0]][0]}:{names[order[0]][1]}", [order[0]])]
    addrs = set()
    for _, ks in wanted:
        for k in ks:
            addrs |= set(per_scan[k])
    where = locate(args.image, addrs)
    for label, ks in wanted:
        cost = collections.Counter()
        for k in ks:
            for a, n in per_scan[k].items():
                cost[key_of(where.get(a, []), args.by)] += n
        total = sum(totals[k] for k in ks) / len(ks)
        mean = " (mean per scan)" if len(ks) > 1 else ""
        print(f"\n{label}: {total:.0f} instructions{mean} by {args.by}")
        for key, n in cost.most_common(args.rows):
            n /= len(ks)
            print(f"  {n:8.1f} {100 * n / total:5.1f}%  {key}")


if __name__ == "__main__":
    main()
