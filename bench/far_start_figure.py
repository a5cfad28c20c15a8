"""docs/figures/far-start.png: the two foot points of `[path] projection`. Top: the paper's RTR
on a 0.5 m helix from rest, 0.11 m off it (inside the tube), run by the orthogonal and the free
form; bottom: the bundled far-start (the Panda from its home posture, far outside a 5 cm helix's
tube), which only the free form can run. The distance to the path is the nearest point of the
curve over the run's range (`geometry.project`: a global search and Newton).

    PYTHONPATH=src python bench/far_start_figure.py [OUT_DIR]      # default docs/figures
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from pathfollow.geometry import project  # noqa: E402
from pathfollow.io import trajectory_columns  # noqa: E402
from pathfollow.plots import projection_figure, save  # noqa: E402
from pathfollow.scenario import build, load_scenario  # noqa: E402

INSIDE = ["path.radius=0.5", "path.rise=0.1", "controller.kp=2", "controller.kd=400", "reference.rate=0.05",
          "initial.offset=[0.1, 0.05]", "simulation.t_end=10", "simulation.output_dt=0.05"]


def columns_with_distance(name: str, sets: list[str]) -> dict:
    built = build(*load_scenario(name, sets))
    result = built.simulate()
    cols = trajectory_columns(result)
    curve = built.loop.frame.curve
    lo, hi = float(np.min(cols["u_path"])) - 3.0, float(np.max(cols["u_path"])) + 3.0
    nearest = jax.jit(jax.vmap(lambda p: project(curve, p, lo, hi, n_grid=8001).distance))
    cols["distance"] = np.asarray(nearest(jnp.asarray(np.stack([cols["x"], cols["y"], cols["z"]], axis=1))))
    print(f"{name} {' '.join(sets[-2:])}: {result.status}, final distance {cols['distance'][-1]:.3g} m")
    return cols


def main(out: Path) -> None:
    both = {form: columns_with_distance("paper-linear", INSIDE + [f"path.projection={form}"])
            for form in ("orthogonal", "free")}
    far = columns_with_distance("far-start", ["simulation.t_end=25"])
    fig = projection_figure(both, far, titles=("RTR inside the tube", "far-start, the Panda"))
    print("wrote", *save(fig, out, "far-start"))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent / "docs" / "figures")
