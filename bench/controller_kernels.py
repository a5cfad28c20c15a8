"""How many kernels XLA's CPU runtime launches for one controller step, and which source lines
make them: the count that the step's latency follows (about 0.5 µs a kernel on top of a fixed
~20 µs a call; bench/RESULTS-controller.md, "Levers").

    .venv/bin/python bench/controller_kernels.py [panda-helix] [--depth 0] [--top 25]

It compiles the scenario's step (`pathfollow.controller`) as the step API does, counts the
operations of the optimized program's entry computation that run as kernels of their own
(fusions, matrix-multiply and LAPACK calls, unfused arithmetic), and attributes each to the
innermost pathfollow source line of its stack (`--depth 1`: the caller of that line)."""

from __future__ import annotations

import argparse
import collections
import os
import re

os.environ.setdefault("EQX_ON_ERROR", "nan")

#: entry-computation operations that are not kernels (no work of their own at run time)
FREE = {"parameter", "get-tuple-element", "bitcast", "constant", "tuple"}


def _table(lines: list[str], name: str) -> dict[int, str]:
    """One of the module's stack tables (FileNames, FunctionNames, FileLocations, StackFrames)."""
    out = {}
    for line in lines[lines.index(name) + 1:]:
        m = re.match(r"(\d+) (.*)", line)
        if not m:
            break
        out[int(m.group(1))] = m.group(2)
    return out


def kernels(hlo: str, depth: int = 0) -> tuple[collections.Counter, collections.Counter]:
    """(kernels by operation, kernels by (file, function, line)) of an optimized HLO module's text."""
    lines = hlo.splitlines()
    files = {k: v.strip('"') for k, v in _table(lines, "FileNames").items()}
    funcs = {k: v.strip('"') for k, v in _table(lines, "FunctionNames").items()}
    locs = {}
    for k, v in _table(lines, "FileLocations").items():
        d = dict(re.findall(r"(\w+)=(\d+)", v))
        file = files[int(d["file_name_id"])]
        if "/pathfollow/" in file:  # the package's own lines (src/ or an installed copy)
            locs[k] = ("pathfollow/" + file.rsplit("/pathfollow/", 1)[1], funcs[int(d["function_name_id"])], int(d["line"]))
    frames = {}
    for k, v in _table(lines, "StackFrames").items():
        d = dict(re.findall(r"(\w+)=(\d+)", v))
        frames[k] = (int(d["file_location_id"]), int(d["parent_frame_id"]))

    def ours(frame_id):
        out, seen = [], set()
        while frame_id in frames and frame_id not in seen:
            seen.add(frame_id)
            loc, frame_id = frames[frame_id]
            if loc in locs:
                out.append(locs[loc])
        return out

    entry = hlo[hlo.index("ENTRY"):]
    entry = entry[:entry.index("\n}")]
    by_op, by_line = collections.Counter(), collections.Counter()
    for line in entry.splitlines()[1:]:
        m = re.search(r"= [^ ]+ ([a-z\-]+)\(", line)
        if not m or m.group(1) in FREE:
            continue
        by_op[m.group(1)] += 1
        f = re.search(r"stack_frame_id=(\d+)", line)
        stack = ours(int(f.group(1))) if f else []
        by_line[stack[depth] if len(stack) > depth else ("(no source)", "", 0)] += 1
    return by_op, by_line


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="panda-helix")
    parser.add_argument("--depth", type=int, default=0, help="0: the innermost pathfollow line; 1: its caller")
    parser.add_argument("--top", type=int, default=25)
    args = parser.parse_args(argv)
    import pathfollow

    ctrl = pathfollow.controller(args.scenario, ["control.period=1e-3", "simulation.t_end=2.0"])
    by_op, by_line = kernels(ctrl.step_fn.lower(*ctrl.arg_specs).compile().as_text(), args.depth)
    print(f"{args.scenario}: {sum(by_op.values())} kernels a step ({', '.join(f'{k} {v}' for k, v in by_op.most_common())})")
    for (file, func, line), count in by_line.most_common(args.top):
        print(f"{count:5d}  {file}:{line}  {func}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
