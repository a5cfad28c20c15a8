"""Load and run a controller file (`pathfollow export-controller`, docs/controller.md) with JAX
alone: this module imports nothing else of pathfollow (a leaf; copy it next to a robot's loop).

The file: the line MAGIC, one line of JSON (the header: format VERSION, sha256, sizes, the
arm's joint count, the stop flags' names, ...), then the numbers (an .npz of the loop's arrays)
and two `jax.export` programs, init and step. The sha256 covers the header (without it) and
everything after it, so a corrupted or truncated file and a file of another version are
refused here, before any step runs."""

import hashlib
import io
import json

MAGIC = b"PATHFOLLOW-CONTROLLER\n"
VERSION = 1
try:  # inside pathfollow: its bad-input base (the command line's one `error:` line, exit 2)
    from ._errors import PathfollowError as _Base

    _BASES = (_Base, ValueError)
except ImportError:  # a copy of this file on its own
    _BASES = (ValueError,)


class ControllerFileError(*_BASES):
    """A file that is not a controller file of this version, or is corrupted."""

    key = "--controller"

    def __init__(self, file, message: str):
        super().__init__(f"{file}: {message}")
        self.file = str(file)


def digest(header: dict, payload: bytes) -> str:
    """The sha256 of a header (its sha256 field left out) and the payload."""
    text = json.dumps({k: v for k, v in header.items() if k != "sha256"}, sort_keys=True).encode()
    return hashlib.sha256(text + b"\n" + payload).hexdigest()


def read_controller_file(path) -> tuple[dict, dict]:
    """(header, {"numbers": bytes, "init": bytes, "step": bytes}), or ControllerFileError."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as err:
        raise ControllerFileError(path, f"cannot be read ({err.strerror or err})") from None
    if not data.startswith(MAGIC):
        raise ControllerFileError(path, "is not a pathfollow controller file (write one with `pathfollow "
                                        "export-controller`)")
    line, _, payload = data[len(MAGIC):].partition(b"\n")
    try:
        header = json.loads(line)
        version, sizes = header["version"], header["sizes"]
    except (ValueError, KeyError, TypeError):
        raise ControllerFileError(path, "is corrupted (its header does not parse)") from None
    if version != VERSION:
        raise ControllerFileError(path, f"is a controller file of version {version}; this loader reads version "
                                        f"{VERSION} (export it again with this pathfollow)")
    if digest(header, payload) != header.get("sha256"):
        raise ControllerFileError(path, "is corrupted (its sha256 does not match its contents)")
    parts, at = {}, 0
    for name in ("numbers", "init", "step"):
        parts[name], at = payload[at:at + sizes[name]], at + sizes[name]
    return header, parts


class LoadedController:
    """A controller file's `init(t0, theta, theta') -> state` and `step(state, t, theta, theta')
    -> (torque, state, signals)`: the state one float64 vector, the signals a dict of NumPy
    arrays by name (e, q1, s, u, singularity_margin, tube, stop (one flag per `stop_names`),
    stopped, and e_rot, saturated where the controller has them)."""

    def __init__(self, path):
        import jax
        import numpy as np

        jax.config.update("jax_enable_x64", True)
        # a robot's loop waits for each result: run it in the calling thread (takes effect when this is the
        # process's first use of JAX; about 60 us less per step on the CPU, docs/controller.md)
        jax.config.update("jax_cpu_enable_async_dispatch", False)
        self.header, parts = read_controller_file(path)
        if self.header.get("lapack") and self.header.get("jaxlib") != _jaxlib_version():
            raise ControllerFileError(path, f"was exported by jaxlib {self.header.get('jaxlib')} with LAPACK calls; "
                                            f"this is jaxlib {_jaxlib_version()} (export it again here)")
        try:
            self.numbers = jax.numpy.asarray(np.load(io.BytesIO(parts["numbers"]), allow_pickle=False))
            self._init, self._step = (_compiled(jax, parts[k]) for k in ("init", "step"))
            layout = self.header["signals"]
            self._signals = [(name, int(np.prod(shape)), tuple(shape), np.dtype(dtype))
                             for name, shape, dtype in zip(layout["names"], layout["shapes"], layout["dtypes"])]
            self.n, self.stop_names = int(self.header["n"]), tuple(self.header["stop_names"])
        except Exception as err:  # noqa: BLE001  (anything a damaged program raises)
            raise ControllerFileError(path, f"is corrupted ({type(err).__name__})") from None

    def init(self, t0, theta, dtheta):
        """The state at t0 from the measured joints; ValueError for a start that fails its check."""
        import numpy as np

        state, checks = self._init(self.numbers, np.float64(t0), np.asarray(theta, float), np.asarray(dtheta, float))
        failed = [k for k, ok in zip(self.header["checks"], np.asarray(checks)) if not ok]
        if failed:
            raise ValueError("the measured start fails its check: " + ", ".join(failed))
        return state

    def step(self, state, t, theta, dtheta):
        """(torque, next state, signals) for the measurement at t."""
        import numpy as np

        torque, state, vec = self._step(self.numbers, state, np.float64(t), np.asarray(theta, float),
                                        np.asarray(dtheta, float))
        vec, signals, at = np.asarray(vec), {}, 0
        for name, size, shape, dtype in self._signals:
            signals[name], at = vec[at:at + size].reshape(shape).astype(dtype), at + size
        return torque, state, signals


def _compiled(jax, data: bytes):
    """An exported program, compiled once for its argument shapes (a compiled call dispatches
    faster than a jitted one)."""
    exported = jax.export.deserialize(bytearray(data))
    specs = [jax.ShapeDtypeStruct(a.shape, a.dtype) for a in exported.in_avals]
    args, _ = jax.tree.unflatten(exported.in_tree, specs)
    return jax.jit(exported.call).lower(*args).compile()


def _jaxlib_version() -> str:
    import jaxlib

    return jaxlib.__version__


def load_controller(path) -> LoadedController:
    """The controller in the file at `path` (ControllerFileError: not one, another version, corrupted)."""
    return LoadedController(path)
