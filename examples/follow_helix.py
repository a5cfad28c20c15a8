"""The paper's linear case from Python: build the objects layer by layer, simulate, inspect.

    python examples/follow_helix.py
"""

import jax.numpy as jnp

from pathfollow.control import DynamicController, KinematicController, Linear, Reference
from pathfollow.geometry import Helix
from pathfollow.robots import RTR
from pathfollow.simulation import ClosedLoop, initial_state, simulate

arm = RTR(variant="physical")  # l2 = 0.9 m, l3 = 1 m, m2 = m3 = 20 kg, g = 9.81 m/s^2
path = Helix(radius=1.0, rise=1.0)  # (42): kappa = tau = 1/2
kinematic = KinematicController(
    arm=arm, curve=path, reference=Reference(s_d=Linear(rate=0.1)), kp=jnp.full(3, 0.05)
)  # law (36), s_d = t/10 (43)
loop = ClosedLoop(plant=arm, controller=DynamicController(kinematic=kinematic, model=arm, kd=jnp.full(3, 50.0)))  # (37)

y0 = initial_state(path, arm, s0=0.0, offset=(0.1, 0.1))  # (theta, theta', s, u)
result = simulate(loop, y0, t_end=300.0, output_dt=1.0)

print(result.status, "at t =", result.t_final, "s")
for t in (0, 50, 100, 300):
    i = int(t)
    print(f"t = {t:3d} s   e_s = {result['e_s'][i]: .3e}   e_2 = {result['e_2'][i]: .3e}   e_3 = {result['e_3'][i]: .3e}")
