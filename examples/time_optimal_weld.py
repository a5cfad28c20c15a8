"""The weld seam as fast as the Panda allows, against the bundled trapezoidal profile: plans
weld-seam-fastest (TOPP-RA), runs its closed loop and draws the time-optimal figure with the
trapezoidal s_d(t) of weld-seam beside it (docs/figures/weld-seam-fastest.png).

    python examples/time_optimal_weld.py [OUT]      # default OUT: out/weld-seam-fastest
"""

import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib
import numpy as np

from pathfollow.io import joint_accelerations, summarize, trajectory_columns
from pathfollow.plots import save, time_optimal_figure
from pathfollow.scenario import build, load_scenario

matplotlib.use("Agg")
out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/weld-seam-fastest")
out.mkdir(parents=True, exist_ok=True)

trapezoid = build(*load_scenario("weld-seam")).loop.controller.kinematic.reference.s_d  # control.Profile
built = build(*load_scenario("weld-seam-fastest"))
result = built.simulate()
summary = summarize(result, scenario_name="weld-seam-fastest", state0=built.state0, loop=built.loop,
                    scenario=built.scenario)
s_d = built.loop.controller.kinematic.reference.s_d  # control.TimeOptimal
t_trap = np.linspace(0.0, float(trapezoid.t_final), 400)
others = [(f"weld-seam's trapezoid (v_max 0.03 m/s, a_max 0.1 m/s²): {float(trapezoid.t_final):.4g} s", t_trap,
           np.asarray(jax.vmap(trapezoid)(jnp.asarray(t_trap))))]
fig = time_optimal_figure(trajectory_columns(result), s_d, accelerations=joint_accelerations(result, built.loop),
                          others=others, title="weld-seam-fastest: the seam as fast as the Panda allows")
save(fig, out, "weld-seam-fastest")
(out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
peak = max(v for kind in ("velocity", "acceleration", "torque") for v in summary["limit_fraction"][kind].values())
print(f"{result.status} at t = {result.t_final:.4g} s; optimal duration {summary['time_optimal']['duration']:.4g} s "
      f"against the trapezoid's {float(trapezoid.t_final):.4g} s; peak fraction of a limit {peak:.4f}; "
      f"peak |e| {max(summary['peak'].values()):.2e} m; wrote {out}/weld-seam-fastest.png")
