"""The instruction mix of one function in a callgrind profile: how many of its executed
instructions are packed floating-point arithmetic, memory moves, shuffles, blends and so on.

bench/RESULTS.md ("The batch kernel against the machine's limit") uses it on the batch kernel:

    FIDELITY_ONLY=x QS_WIDTH=avx2 valgrind --tool=callgrind --dump-instr=yes \\
        --callgrind-out-file=cg.out target/release/examples/bench_cases fidelity --repeat 1
    python3 bench/instruction_mix.py cg.out target/release/examples/bench_cases group_avx2 \\
        --per 384000

(the fidelity case flies 2 × 512 flights of 1500 steps, 384,000 RK4 steps of a group of four
lanes: `--per` divides the counts by it). The executed count of each instruction address comes
from callgrind (`--dump-instr=yes`), its mnemonic from `objdump -d`; with `--where MNEMONIC,...`
the script also says which source lines (innermost three inlined frames, `addr2line -i`) those
instructions come from.
"""

import argparse
import collections
import re
import subprocess


def counts_of(cg, name):
    """Executed instructions per address of the functions whose name contains `name`."""
    counts = collections.Counter()
    names = {}
    addr = line = 0
    inside = after_call = False

    def step(tok, prev):
        if tok == "*":
            return prev
        if tok[0] in "+-":
            return prev + int(tok, 0)
        return int(tok, 0)

    for raw in open(cg):
        raw = raw.rstrip("\n")
        m = re.match(r"c?fn=\((\d+)\)(?: (.*))?", raw)
        if m:
            if m.group(2):
                names[m.group(1)] = m.group(2)
            if raw.startswith("fn="):
                inside = name in names.get(m.group(1), "")
            continue
        if raw.startswith("calls="):
            after_call = True  # the next line is the call's cost, inclusive: skip it
            continue
        if not raw or not (raw[0].isdigit() or raw[0] in "+-*"):
            continue
        parts = raw.split()
        addr = step(parts[0], addr)
        if len(parts) >= 2:
            line = step(parts[1], line)
        if after_call:
            after_call = False
            continue
        if inside and len(parts) >= 3:
            counts[addr] += int(parts[2])
    return counts


def mnemonics(exe, lo, hi):
    out = subprocess.run(
        ["objdump", "-d", "--no-show-raw-insn", f"--start-address={lo}", f"--stop-address={hi + 16}", exe],
        capture_output=True, text=True, check=True,
    ).stdout
    mn = {}
    for l in out.splitlines():
        m = re.match(r"\s*([0-9a-f]+):\s+(\S+)\s*(.*)", l)
        if m:
            mn[int(m.group(1), 16)] = (m.group(2), m.group(3))
    return mn


ARITH = ("add", "sub", "mul", "div", "sqrt", "max", "min", "fmadd", "fmsub")


def kind(op, args):
    if op.startswith("v") and op[-2:] in ("pd", "sd") and any(op.startswith("v" + k) for k in ARITH):
        return "fp arithmetic, " + ("packed" if op.endswith("pd") else "scalar")
    if op.startswith(("vmov", "mov")):
        return "move, " + ("memory" if "(" in args else "register")
    if op.startswith(("vblend", "vcmp", "vand", "vor", "vxor")):
        return "blend, compare, logic"
    if op.startswith("v") and any(k in op for k in ("perm", "shuf", "unpck", "insert", "extract", "broadcast")):
        return "shuffle"
    return "other"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("callgrind_out")
    ap.add_argument("exe")
    ap.add_argument("function", help="a part of the function's name, e.g. group_avx2")
    ap.add_argument("--per", type=float, default=1.0, help="divide every count by this")
    ap.add_argument("--where", help="comma-separated mnemonic prefixes to attribute to source lines")
    a = ap.parse_args()
    counts = counts_of(a.callgrind_out, a.function)
    if not counts:
        raise SystemExit(f"no instructions of a function named like {a.function!r}")
    mn = mnemonics(a.exe, min(counts), max(counts))
    total = sum(counts.values())
    by_kind, by_op = collections.Counter(), collections.Counter()
    for addr, c in counts.items():
        op, args = mn.get(addr, ("?", ""))
        by_kind[kind(op, args)] += c
        by_op[op] += c
    print(f"{'total':24s} {total / a.per:14,.1f}")
    for k, c in by_kind.most_common():
        print(f"{k:24s} {c / a.per:14,.1f} {100 * c / total:5.1f} %")
    print()
    for op, c in by_op.most_common(25):
        print(f"{op:24s} {c / a.per:14,.1f} {100 * c / total:5.1f} %")
    if a.where:
        want = a.where.split(",")
        sel = [(addr, c) for addr, c in counts.items() if mn.get(addr, ("?",))[0].startswith(tuple(want))]
        out = subprocess.run(
            ["addr2line", "-a", "-i", "-e", a.exe] + [hex(addr) for addr, _ in sel],
            capture_output=True, text=True, check=True,
        ).stdout.splitlines()
        loc, cur = {}, None
        for l in out:
            if l.startswith("0x"):
                cur = int(l, 16)
                loc[cur] = []
            else:
                loc[cur].append(l.split("/")[-1].split(" ")[0])
        agg = collections.Counter()
        for addr, c in sel:
            agg[" < ".join(loc.get(addr, [])[:3])] += c
        print()
        for k, c in agg.most_common(30):
            print(f"{c / a.per:12,.1f}  {k}")


if __name__ == "__main__":
    main()
