"""The columns of a sweep's files in words (Markdown): metrics.parquet, one row per case, in the
order `run_sweep` writes them (tests/test_design_contracts.py checks that order on its table), and
trajectories.parquet; docs/reference/metrics-parquet.md is generated from these (`make docs`).
Names as written: `peak_u1..n` one per joint, several separated by ", ", `<key>` one per swept key."""

from __future__ import annotations

#: metrics.parquet's columns, (names, meaning), in their order
METRIC_DOCS: tuple[tuple[str, str], ...] = (
    ("case", "the case's index, 0, 1, …"),
    ("<key>", "one column per swept key, named by the key (e.g. `controller.kp`, `initial.offset[0]`), holding "
              "the case's value"),
    ("status, event, reason", "strings from the outcome (`Kind.status`, `Kind.event`, the message); `event` and "
                              "`reason` are `\"\"` for a completed case"),
    ("final_e_s, final_e_2, final_e_3", "errors at the end of the run, m"),
    ("peak_e_s, peak_e_2, peak_e_3", "max |e|, m"),
    ("t_tol_e_s, t_tol_e_2, t_tol_e_3", "first time after which |e| < tol (`--tol`, default 1e-3 m) stays, s; "
                                        "NaN if never"),
    ("peak_u1..n", "max |u| per joint"),
    ("t_final", "s, where the run ended"),
    ("num_steps, num_rejected_steps", "solver statistics (integers; sampled control: the RK4 steps)"),
)

#: metrics.parquet's rows that are not a run
INVALID_DOC = ("A case whose start is impossible (`check_start` fails) is a row with status `invalid` and event "
               "`initial`, its floating-point metrics NaN.")

#: trajectories.parquet's columns (`--save-trajectories`, long form: one row per case and output time)
TRAJECTORIES_DOCS: tuple[tuple[str, str], ...] = (
    ("case", "the case's index"),
    ("t", "the output time, s"),
    ("e_s, e_2, e_3", "the errors, m (`sweep.TRAJECTORY_SIGNALS`: e)"),
    ("x, y, z", "the end-effector, m (p)"),
    ("u1..n", "the torques (torque); rows after a case stopped hold NaN"),
)
