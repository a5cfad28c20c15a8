"""The paper's linear case from Python: build the objects layer by layer, simulate, inspect.

    python examples/follow_helix.py
"""

import jax.numpy as jnp

from pathfollow.control import DynamicController, KinematicController, Linear, Reference
from pathfollow.geometry import FrenetFrame, Helix
from pathfollow.io import trajectory_columns
from pathfollow.plants import RigidBodyPlant
from pathfollow.robots import RTR
from pathfollow.simulation import ClosedLoop, initial_state, simulate

arm = RTR(variant="physical")  # l2 = 0.9 m, l3 = 1 m, m2 = m3 = 20 kg, g = 9.81 m/s^2
path = Helix(radius=1.0, rise=1.0)  # (42): kappa = tau = 1/2
kinematic = KinematicController(
    frame=FrenetFrame(path), reference=Reference(s_d=Linear(rate=0.1)), kp=jnp.full(3, 0.05)
)  # law (36), s_d = t/10 (43)
controller = DynamicController(model=arm, kinematic=kinematic, kd=jnp.full(3, 50.0))  # (37)
loop = ClosedLoop(plant=RigidBodyPlant(arm), controller=controller)  # the plant is the arm's own dynamics (1)

state0 = initial_state(loop, s0=0.0, offset=(0.1, 0.1))  # LoopState(plant=JointState(theta, dtheta), s, u)
result = simulate(loop, state0, t_end=300.0, output_dt=1.0)

print(result.status, "at t =", result.t_final, "s")
cols = trajectory_columns(result)  # the columns of trajectory.csv, by name
for t in (0, 50, 100, 300):
    i = int(t)
    print(f"t = {t:3d} s   e_s = {cols['e_s'][i]: .3e}   e_2 = {cols['e_2'][i]: .3e}   e_3 = {cols['e_3'][i]: .3e}")
