"""The robustness study (issue 10, `pathfollow study robustness`): the paper's RTR on its helix
with the last link 20 % heavier than the controller's model (the paper's "parametric
uncertainty"), torque limits and measurement noise, sampled at 1 ms and 10 ms, on MuJoCo (or the
JAX plant) - the computed-torque law (37) against the adaptive law. Bundled scenario:
`robustness`; each case is it with a few overrides."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

#: the adaptive law's Gamma at 1 ms; at another period T it is scaled to keep Gamma T (the gain of
#: the estimate's once-per-period update) the same: the update is stable for Gamma |Y|^2 T / K_d < 2
GAMMA_AT_1MS = 200.0


@dataclasses.dataclass(frozen=True)
class RobustnessCase:
    """One run of the study: the law and the control period [s]."""

    law: str
    period: float

    @property
    def name(self) -> str:
        return f"{self.law}-{self.period * 1e3:g}ms"

    @property
    def gamma(self) -> float:
        return GAMMA_AT_1MS * 1e-3 / self.period

    def overrides(self, engine: str) -> list[str]:
        items = [f"control.period={self.period!r}", f"controller.law={self.law}", f"plant.engine={engine}"]
        if self.law == "adaptive":
            items.append(f"controller.gamma={self.gamma!r}")
        return items


ROBUSTNESS_CASES = tuple(RobustnessCase(law, period) for law in ("computed", "adaptive") for period in (1e-3, 1e-2))


def robustness_study(out: Path, *, engine: str = "mujoco", t_end: float | None = None, console=None,
                     exported=None) -> list[Path]:
    """Run the four cases, write <case>.csv (trajectory), <case>.summary.json, <case>.parameters.csv
    (adaptive), robustness.png/.svg and robustness.md into `out` (staged: all or nothing).
    `exported`: the program cache (`simulation.ExportedSolveCache`) the runs take their programs
    from where their method takes one. Returns the written paths."""
    from ..io import parameter_columns, staged, summarize, trajectory_columns, write_csv, write_json
    from ..scenario import build, load_scenario

    runs = []
    with staged(out) as stage:
        for case in ROBUSTNESS_CASES:
            overrides = case.overrides(engine) + ([] if t_end is None else [f"simulation.t_end={float(t_end)!r}"])
            if console is not None:
                console.print(f"running {case.name} on {engine} ...", markup=False)
            built = build(*load_scenario("robustness", overrides))
            start = time.perf_counter()
            result = built.simulate(progress=False, exported=exported)
            wall = time.perf_counter() - start
            summary = summarize(result, scenario_name=f"robustness {case.name}", state0=built.state0, wall_s=wall,
                                loop=built.loop, scenario=built.scenario)
            columns = trajectory_columns(result)
            params = parameter_columns(result, built.loop)
            write_csv(stage / f"{case.name}.csv", columns)
            write_json(stage / f"{case.name}.summary.json", summary)
            if params is not None:
                write_csv(stage / f"{case.name}.parameters.csv", params)
            runs.append((case, built, result, columns, params, summary))
        _figure(stage, runs)
        _report(stage / "robustness.md", runs, engine)
        names = sorted(f.name for f in stage.iterdir())
    return [Path(out) / n for n in names]


def _true_parameters(built) -> dict[str, float]:
    """The simulated arm's inertial parameters by name (what the adaptive law should find): the
    robot's arm with the plant's mass scale and payload, whichever engine simulates it."""
    from ..scenario import plant_arm

    plant = built.scenario.plant
    payload = (None, None) if plant.payload is None else (plant.payload.mass, plant.payload.com)
    arm = plant_arm(built.arm, plant.mass_scale, *payload)
    return dict(zip(arm.inertial_parameter_names(), np.asarray(arm.inertial_parameters()).tolist()))


def _figure(stage: Path, runs) -> None:
    """robustness.png/.svg: |e| (log) against t, the torques as received relative to their
    limits (1: saturated), the adaptive estimates against the true masses."""
    from ..plots import figure, save

    fig = figure(figsize=(12, 3.6))
    ax_e, ax_u, ax_p = (fig.add_subplot(1, 3, i) for i in (1, 2, 3))
    colours = {"computed": "#c0392b", "adaptive": "#1b6ca8"}
    for case, built, _, columns, params, _ in runs:
        style = "-" if case.period < 5e-3 else "--"
        e = np.linalg.norm(np.stack([columns[k] for k in ("e_s", "e_2", "e_3")]), axis=0)
        label = f"{case.law}, T = {case.period * 1e3:g} ms"
        ax_e.semilogy(columns["t"], np.maximum(e, 1e-12), style, color=colours[case.law], lw=1, label=label)
        limit = np.asarray(built.loop.plant.torque_limit)
        n = len(limit)
        usage = np.max(np.abs(np.stack([columns[f"u{i + 1}"] for i in range(n)])) / limit[:, None], axis=0)
        ax_u.plot(columns["t"], usage, style, color=colours[case.law], lw=0.8, label=label)
        if params is not None:
            for k, name in enumerate(n for n in params if n != "t"):
                ax_p.plot(params["t"], params[name], style, color=("#1b6ca8", "#1e8449")[k % 2], lw=1,
                          label=f"{name}, T = {case.period * 1e3:g} ms")
    ax_u.axhline(1.0, color="0.3", lw=0.8, ls=":", label="limit")
    for name, value in _true_parameters(runs[0][1]).items():
        ax_p.axhline(value, color="0.3", lw=0.8, ls=":")
        ax_p.annotate(f"true {name}", (0, value), textcoords="offset points", xytext=(4, 3), fontsize=8, color="0.3")
    ax_e.set(xlabel="t [s]", ylabel="|e| [m]", title="path error |(e_s, e_2, e_3)|")
    ax_u.set(xlabel="t [s]", ylabel="max_i |u_i| / limit_i", title="torques as received, against their limits")
    ax_p.set(xlabel="t [s]", ylabel="estimate [kg]", title="adaptive law: estimated masses")
    for ax in (ax_e, ax_u, ax_p):
        ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    save(fig, stage, "robustness")


def _report(path: Path, runs, engine: str) -> None:
    """robustness.md: the setting and one row per case."""
    base = runs[0][1].scenario
    lines = [
        "# Robustness study: unknown payload, torque limits, noise, sampled control",
        "",
        f"Plant: {engine} (`plant.engine`); the paper's RTR on its helix, link 3 {base.plant.mass_scale[2]:g} x the "
        f"controller's model (m3 {base.robot.m3 * base.plant.mass_scale[2]:g} kg against {base.robot.m3:g} kg), "
        f"torque limits "
        f"{base.plant.torque_limit} (N m, N, N m), noise sigma_theta = {base.plant.noise_theta[0]:g}, sigma_dtheta = "
        f"{base.plant.noise_dtheta[0]:g}; K_p = {base.controller.kp[0]:g}, K_d = {base.controller.kd[0]:g}; "
        f"t_end = {base.simulation.t_end:g} s. Adaptive: Gamma = {GAMMA_AT_1MS:g} at 1 ms, scaled with 1/T.",
        "",
        "| case | outcome | max \\|e\\| over the last 5 s [m] | saturated (u1, u2, u3) | estimate (m2, m3) [kg] | wall [s] |",
        "|---|---|---|---|---|---|",
    ]
    for case, _, result, columns, params, summary in runs:
        t = columns["t"]
        e = np.linalg.norm(np.stack([columns[k] for k in ("e_s", "e_2", "e_3")]), axis=0)
        late = e[t >= t[-1] - 5.0]
        sat = summary.get("saturated_fraction", {})
        estimate = "—" if params is None else ", ".join(f"{params[n][-1]:.4f}" for n in params if n != "t")
        lines.append(f"| {case.name} | {result.outcome_name} | {np.max(late):.3e} | "
                     + ", ".join(f"{100 * v:.1f} %" for v in sat.values()) + f" | {estimate} | {summary['wall_s']:.1f} |")
    lines += [
        "",
        "Reading it: the computed-torque law (37) meets the missing gravity force of the payload only through",
        "K_d (theta' - theta'_ref), so the arm lags its reference by about 0.2 m3 g / (K_d K_p) - a steady error of",
        "decimetres. The adaptive law estimates (m2, m3) on line and removes it down to what noise and the hold",
        "leave. Its slow direction is m2 - m3, seen only through joint 3's gravity torque at cos(theta3) = 0.1 on",
        "this helix; at 10 ms Gamma is ten times smaller (the once-per-period update stays stable), so it converges",
        "ten times more slowly.",
        "",
    ]
    path.write_text("\n".join(lines), encoding="utf-8")
