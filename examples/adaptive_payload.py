"""An unknown payload from Python: the controller's model of the RTR has m3 = 20 kg, the simulated
arm carries 24 kg. The computed-torque law (37) keeps a steady error; the adaptive law (Slotine-Li)
estimates (m2, m3) on line and removes it.

    python examples/adaptive_payload.py
"""

import jax.numpy as jnp

from pathfollow.control import AdaptiveController, DynamicController, KinematicController, Linear, Reference, regressor
from pathfollow.geometry import FrenetFrame, Helix
from pathfollow.plants import RigidBodyPlant
from pathfollow.robots import RTR
from pathfollow.simulation import ClosedLoop, initial_state, simulate

model = RTR()  # what the controller believes: m2 = m3 = 20 kg
plant = RigidBodyPlant(RTR(m3=24.0))  # what the world is: link 3 20 % heavier
kinematic = KinematicController(frame=FrenetFrame(Helix(radius=1.0, rise=1.0)), reference=Reference(s_d=Linear(rate=0.1)),
                                kp=jnp.full(3, 1.0))  # (36)
laws = {
    "computed torque (37)": DynamicController(model=model, kinematic=kinematic, kd=jnp.full(3, 50.0)),
    "adaptive": AdaptiveController(model=model, kinematic=kinematic, kd=jnp.full(3, 50.0),
                                   gamma=jnp.full(2, 200.0), adapted=[0, 1]),  # estimate m2 and m3
}
for name, controller in laws.items():
    loop = ClosedLoop(plant=plant, controller=controller)
    result = simulate(loop, initial_state(loop, offset=(0.1, 0.1)), t_end=30.0, output_dt=1.0)
    e = jnp.linalg.norm(result.signals.e[-1])
    estimate = "" if result.states.controller is None else f", estimate (m2, m3) = {result.states.controller[-1]}"
    print(f"{name:22s} |e(30 s)| = {float(e):.2e} m{estimate}")

# the regressor: Y pi = M a + C(theta, theta') v + D, linear in pi = (m2, m3), by automatic differentiation
theta, dtheta, v, a = (jnp.array(x) for x in ([0.1, 0.2, 0.3], [0.4, -0.5, 0.6], [0.1, 0.1, 0.1], [1.0, 0.0, -1.0]))
Y = regressor(model, theta, dtheta, v, a)
print("Y =", Y, "\nY (20, 24) - true torque =", Y @ jnp.array([20.0, 24.0]) - plant.arm.reference_torque(theta, dtheta, v, a))
