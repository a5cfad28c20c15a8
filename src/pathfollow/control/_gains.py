"""K_d of the dynamic law (37) against the arm's inertia. Its velocity errors decay as
de/dt = -M^-1 K_d e: at the rates of M^-1 K_d's eigenvalues, about K_d,i / M_ii. A K_d much
larger than the inertia it acts on makes the closed loop stiff - the paper's K_d = 50 on a
UR10's wrist (M_66 about 5e-4 kg m^2) decays at 1e5 /s, and an explicit solver crawls at steps
of 1e-5 s to max_steps - so the default K_d of an arm from a file is `damping_gains`: about
`KD_RATE` = 10/s times M's diagonal at the arm's home posture (the bundled file-arm scenarios'
rule), and a run that stops at max_steps names the stiffest joint (`stiffness`)."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

#: the rate [1/s] at which the default K_d makes an arm's velocity errors decay (`damping_gains`)
KD_RATE = 10.0
#: a closed-loop rate [1/s] above which a run's max_steps stop names K_d as its likely cause
STIFF_RATE = 1e3


def _home(model) -> np.ndarray:
    home = getattr(model, "home", None)
    if home is not None:
        return np.asarray(home, dtype=float)
    lower, upper = (np.asarray(x, dtype=float) for x in model.joint_limits())
    return np.clip(np.zeros(model.n_joints), lower, upper)


def inertia_diagonal(model, theta=None) -> np.ndarray:
    """M's diagonal at `theta` (default: the model's home posture, else zero within its limits)."""
    theta = _home(model) if theta is None else np.asarray(theta, dtype=float)
    return np.diag(np.asarray(model.mass_matrix(jnp.asarray(theta)), dtype=float)).copy()


def damping_gains(model, theta=None, rate: float = KD_RATE) -> list[float]:
    """K_d = `rate` times M's diagonal at `theta` (default: home), each to two significant digits:
    the velocity errors of (37) then decay at about `rate` on every joint (not stiff)."""
    return [float(f"{rate * m:.2g}") for m in inertia_diagonal(model, theta)]


@dataclasses.dataclass(frozen=True)
class Stiffness:
    """How fast K_d makes the velocity errors decay against M (at home): `rate` [1/s], the largest
    eigenvalue of M^-1 K_d; `joint` (from 1), the joint of the largest K_d,i / M_ii, with its `kd`
    and `inertia` M_ii; `smallest` the arm's smallest M_ii; `suggested`, `damping_gains`."""

    rate: float
    joint: int
    kd: float
    inertia: float
    smallest: float
    suggested: list[float]

    @property
    def stiff(self) -> bool:
        return self.rate > STIFF_RATE

    def __str__(self) -> str:
        return (f"K_d = {self.kd:.3g} on joint {self.joint}, whose inertia M_{self.joint}{self.joint} = "
                f"{self.inertia:.2g} (the arm's smallest M_ii: {self.smallest:.2g}) at home, makes the velocity errors "
                f"decay at up to {self.rate:.2g} /s (the largest eigenvalue of M^-1 K_d): a stiff loop; try controller.kd "
                f"= {self.suggested} (about {KD_RATE:g}/s times M's diagonal, the default for an arm from a file)")


def stiffness(model, kd) -> Stiffness:
    """K_d (one per joint, or one for all) against `model`'s M at home."""
    m = np.asarray(model.mass_matrix(jnp.asarray(_home(model))), dtype=float)
    diagonal = np.diag(m)
    kd = np.broadcast_to(np.asarray(kd, dtype=float), diagonal.shape)
    root = np.sqrt(kd)  # M^-1 K_d is similar to K_d^1/2 M^-1 K_d^1/2, symmetric
    rate = float(np.max(np.linalg.eigvalsh(root[:, None] * np.linalg.inv(m) * root[None, :])))
    j = int(np.argmax(kd / diagonal))
    return Stiffness(rate=rate, joint=j + 1, kd=float(kd[j]), inertia=float(diagonal[j]),
                     smallest=float(np.min(diagonal)), suggested=[float(f"{KD_RATE * x:.2g}") for x in diagonal])
