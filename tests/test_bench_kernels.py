"""bench/controller_kernels.py, the count of XLA kernels a controller step launches and the source
line of each (the measure the step's latency follows: bench/RESULTS-controller.md, "Levers")."""

import sys
from pathlib import Path

import pathfollow

BENCH = Path(__file__).resolve().parent.parent / "bench"
sys.path.insert(0, str(BENCH))

import controller_kernels  # noqa: E402


def test_every_kernel_of_the_step_is_counted_and_most_are_traced_to_a_line_of_ours():
    ctrl = pathfollow.controller("paper-linear", ["control.period=1e-3", "simulation.t_end=1.0"])
    hlo = ctrl.step_fn.lower(*ctrl.arg_specs).compile().as_text()
    by_op, by_line = controller_kernels.kernels(hlo)
    entry = hlo[hlo.index("ENTRY"):]
    entry = entry[:entry.index("\n}")]
    fusions = sum(" fusion(" in line for line in entry.splitlines())
    assert fusions > 10 and by_op["fusion"] == fusions
    assert sum(by_line.values()) == sum(by_op.values())
    ours = sum(n for (file, _, _), n in by_line.items() if file.startswith("pathfollow/") and file.endswith(".py"))
    assert ours >= 0.9 * sum(by_op.values()), by_line.most_common(5)
    assert any(file == "pathfollow/robots/_rtr.py" or file.startswith("pathfollow/geometry/") for file, _, _ in by_line)
