"""jamdem from Python: scenes, a simulation and its protocol phases, the state as numpy arrays.

The engine is the one `jamdem run` uses (the extension module _jamdem, built with the rest by
CMake when pybind11 is found): the same scene checks and error messages, the same kernels and
backends, the same protocol code, so the same scene gives the same bits from Python and from
the command line. docs/python.md has the guide and the examples.
"""
import json as _json
import math as _math
import os as _os

from . import _jamdem
from ._jamdem import CheckpointError, RunError, Scene, SceneError, backends

__version__ = _jamdem.__version__
engine_commit = _jamdem.engine_commit
default_scene_toml = _jamdem.default_scene_toml

__all__ = ["Scene", "Simulation", "SceneError", "CheckpointError", "RunError", "StaleViewError", "scene",
           "scene_from_dict", "read", "backends"]


# ---- scenes

def _toml_value(v, key):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if _math.isnan(v):
            return "nan"
        if _math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _json.dumps(v)  # a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x, key) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x, key + '.' + k)}" for k, x in v.items()) + " }"
    if hasattr(v, "item"):  # a numpy scalar
        return _toml_value(v.item(), key)
    raise SceneError(f"<dict>: key '{key}': a {type(v).__name__} cannot be a scene value "
                     "(numbers, strings, booleans and lists of them)")


def _dict_to_toml(d):
    lines = []
    for section, body in d.items():
        if not isinstance(body, dict):
            lines.append(f"{section} = {_toml_value(body, section)}")
    for section, body in d.items():
        if isinstance(body, dict):
            lines.append(f"[{section}]")
            lines += [f"{k} = {_toml_value(v, section + '.' + k)}" for k, v in body.items()]
    return "\n".join(lines) + "\n"


def scene_from_dict(d, set=(), base_dir="."):
    """A scene from a dict of sections, {"box": {"width": 30.0}, "contact": {"mu": 0.4}, ...}: the
    keys and checks of a scene file, errors as SceneError naming the key."""
    if not isinstance(d, dict):
        raise TypeError("scene_from_dict takes a dict of sections")
    try:
        return Scene.from_toml(_dict_to_toml(d), list(set), "<dict>", base_dir)
    except SceneError as e:
        if not e.where.startswith("<dict>:"):
            raise  # an override's or a particle file's error names its own place
        # the line is one of the TOML text made from the dict: the key names the place
        err = SceneError(f"<dict>: key '{e.key}': {e.reason}" if e.key else str(e).replace(e.where, "<dict>", 1))
        err.where, err.key, err.reason = "<dict>", e.key, e.reason
        raise err from None


def scene(source=None, set=()):
    """A Scene from None (the default scene), a Scene, a dict of sections, a path to a scene
    file, or TOML text (a string with a newline in it); set: overrides "section.key=value"."""
    set = list(set)
    if source is None:
        return Scene.default(set)
    if isinstance(source, Scene):
        return Scene.from_toml(source.toml, set, source.origin) if set else source
    if isinstance(source, dict):
        return scene_from_dict(source, set)
    if isinstance(source, _os.PathLike) or (isinstance(source, str) and "\n" not in source):
        return Scene.from_file(_os.fspath(source), set)
    if isinstance(source, str):
        return Scene.from_toml(source, set)
    raise TypeError(f"a scene is None, a Scene, a dict, a path or TOML text, not {type(source).__name__}")


# ---- the simulation

class StaleViewError(RuntimeError):
    """A view of the engine's storage was used after the simulation stepped."""


class Views:
    """numpy views of the engine's particle arrays, in storage order (slot k holds particle id[k]).

    x, y, vx, vy, theta, omega are writable: a write is the state the next step starts from.
    fx, fy, torque, diameter and id are read-only. The engine reorders its storage and
    exchanges its buffers while it steps, so views are valid only until the next call that
    steps: after it, reading through this object raises StaleViewError; take new ones with
    sim.views(). (An array taken out of it before then is not checked.)"""

    _names = ("x", "y", "vx", "vy", "theta", "omega", "fx", "fy", "torque", "diameter", "id")

    def __init__(self, sim):
        object.__setattr__(self, "_sim", sim)
        d = sim._sim.views()
        object.__setattr__(self, "_generation", d.pop("generation"))
        object.__setattr__(self, "_arrays", d)

    def _check(self):
        if self._sim._sim.generation != self._generation:
            raise StaleViewError("these views were taken before the simulation stepped; take new ones with "
                                 "sim.views()")

    def __getattr__(self, name):
        arrays = object.__getattribute__(self, "_arrays")
        if name not in arrays:
            raise AttributeError(name)
        self._check()
        return arrays[name]

    def __getitem__(self, name):
        return self.__getattr__(name)

    def __setattr__(self, name, value):
        raise AttributeError("write into the arrays (views.x[:] = ...), not over them")

    def keys(self):
        return list(self._arrays)


def _loads(text):
    return _json.loads(text)


class Simulation:
    """A scene's system, a backend and the protocol's phases.

    scene: what scene() takes (None: the default scene); backend: "auto", "scalar", "simd",
    "omp", "omp-simd" (":avx2"/":avx512"), every one giving the same bits; threads: for the
    omp backends. The state starts as `jamdem run` builds it from the scene."""

    def __init__(self, scene_source=None, backend="auto", threads=1, set=(), parallel_min=None, _sim=None):
        if _sim is not None:
            self._sim = _sim
            return
        sc = scene(scene_source, set)
        args = (sc, backend, threads) if parallel_min is None else (sc, backend, threads, parallel_min)
        self._sim = _jamdem._Simulation(*args)

    # phases
    def step(self, n=1):
        """n steps of the scene's integrator."""
        self._sim.step(int(n))

    def jump(self):
        """The next compaction jump (protocol.delta_w every delta_tau, the affine remap): a dict
        with jump, step, time, width, height, phi (interior) and pressure_wall (dynamic)."""
        return self._sim.jump()

    def relax(self):
        """Relaxes to a static state by the scene's criterion and measures it: the record of
        the run's /measurements (phi, pressure, z, psi6, relax_steps, reached, ...)."""
        return self._sim.relax()

    def biaxial_increment(self):
        """The next increment of the scene's [biaxial] test from the last relax(): its row
        (eps_yy, sigma_xx, sigma_yy, ... and the relaxed record); results() has E and nu."""
        return self._sim.biaxial_increment()

    def deform(self, sx, sy):
        """The affine map of a jump: walls about the box centre and every disk centre scaled by
        (sx, sy); velocities, spins and u^t kept, the multistep history restarted."""
        self._sim.deform(float(sx), float(sy))

    def measure(self):
        """The measurement of the current state (as relax() measures, without relaxing)."""
        return self._sim.measure()

    def observe(self):
        """Energies, contact counts and wall pressures of the current state."""
        return self._sim.observe()

    def run(self, out=None, progress=False):
        """The scene's whole protocol from the current state, as `jamdem run` runs it; returns
        the summary `jamdem run --json` prints. out: also write the run's HDF5 file there."""
        return _loads(self._sim.run(_os.fspath(out) if out else "", progress))

    def restart_integrator(self):
        """Forget the multistep history: the next step starts the integrator again."""
        self._sim.restart_integrator()

    def copy(self, backend=None, threads=None):
        """An independent copy (a fork) of the state and the phases, on the same or another backend."""
        return Simulation(_sim=self._sim.copy(backend or "", threads or 0))

    fork = copy

    def checkpoint(self, path):
        """Writes the whole state (system, time series, the phases) to a checkpoint file."""
        self._sim.checkpoint(_os.fspath(path))

    @classmethod
    def resume(cls, path, backend="auto", threads=1):
        """The simulation of a checkpoint written by checkpoint(), on this backend."""
        return cls(_sim=_jamdem._Simulation.resume(_os.fspath(path), backend, threads))

    # the state
    def views(self):
        """numpy views of the engine's arrays (see Views): no copy, valid until the next step."""
        return Views(self)

    def state(self):
        """Copies of the state in id order: id, x, y, vx, vy, theta, omega, diameter, fx, fy,
        torque, rattler, box, step, time, state_hash."""
        return self._sim.state()

    def contacts(self):
        """The contact network: i, j (ids; a wall partner j is -1 left, -2 right, -3 bottom,
        -4 top), fn, ft, ut, sliding; pairs first, then walls."""
        return self._sim.contacts()

    def results(self):
        """What the phases found so far: compaction rows, biaxial rows, the final relaxed
        record, E, nu and the counts."""
        return self._sim.results()

    def time_series(self):
        """The sampled observables: step, time, kinetic_energy, potential_energy, pressure_wall,
        n_contacts."""
        return self._sim.time_series()

    state_hash = property(lambda self: self._sim.state_hash, doc="the state hash `jamdem run` prints")
    scene = property(lambda self: self._sim.scene)
    n = property(lambda self: self._sim.n, doc="number of disks")
    step_count = property(lambda self: self._sim.step_count, doc="steps of the state")
    time = property(lambda self: self._sim.time)
    steps_run = property(lambda self: self._sim.steps_run, doc="every step this simulation ran")
    backend = property(lambda self: self._sim.backend)
    threads = property(lambda self: self._sim.threads)
    box = property(lambda self: self._sim.box, doc="(xlo, xhi, ylo, yhi)")

    def __repr__(self):
        return f"<jamdem.Simulation {self.n} disks, step {self.step_count}, {self.backend}>"


# ---- output files

def read(path):
    """A jamdem HDF5 file (run, sweep, trajectory) as plain structures: each group a dict of its
    members, each dataset a numpy array (a string dataset a str), the group's attributes under
    "@attrs" and each dataset's attributes (unit, description, columns) under "@meta"."""
    import h5py
    import numpy as np

    def value(v):
        if isinstance(v, bytes):
            return v.decode()
        if isinstance(v, np.ndarray) and v.dtype.kind in "SO":
            return [value(x) for x in v.tolist()]
        if isinstance(v, np.generic):
            return v.item()
        return v

    def group(g):
        d = {"@attrs": {k: value(v) for k, v in g.attrs.items()}, "@meta": {}}
        for name, obj in g.items():
            if isinstance(obj, h5py.Group):
                d[name] = group(obj)
            else:
                data = obj[()]
                if obj.dtype.kind in "SO" or h5py.check_string_dtype(obj.dtype):
                    data = value(data)
                d[name] = data
                if obj.attrs:
                    d["@meta"][name] = {k: value(v) for k, v in obj.attrs.items()}
        return d

    with h5py.File(_os.fspath(path), "r") as f:
        return group(f)
