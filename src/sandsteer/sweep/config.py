"""The configuration of a sweep (SPEC §7, Algorithm 1): what decides its numbers, as one record.

A sweep is described by a :class:`SweepConfig`; its :meth:`SweepConfig.identity` (plain JSON,
rover and medium as resolved TOML) goes into the manifest, so a folder says exactly what was
run and a resumed sweep rebuilds the same configuration from it. The number of runs is not
part of the identity: the first N points of the design are the same for any longer design,
so asking a folder for more runs grows its sweep, and for fewer selects over its first ones.
"""

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field

from ..errors import InputError
from ..force import DEFAULT_QUADRATURE, QUADRATURE_BEFORE
from ..integration import DEFAULT_INTEGRATION, STUDY_INTEGRATION
from ..rover.simulate import Command, SimulationSettings, default_duration_s
from ..rover.spec import RoverSpec, rover_from_dict
from ..task import ArcTask
from ..terrain.media import PRESETS, Medium, medium_from_dict
from .space import ParameterSpace, sobol_design


@dataclass(frozen=True)
class SweepConfig:
    """Everything that decides a sweep's numbers: the arc radius [m], the parameter space and
    its design (samples: the first that many runs, seed), the rover, the medium and model, the integration (dt_s,
    duration_s = T_max or None for the default of SPEC §7; contact_filter_s, integrator and
    jacobian_every, jacobian_mesh as in :class:`~sandsteer.rover.simulate.SimulationSettings`), the FL reference
    speed [RPM], the dynamic term, and pruning (prune_eps_m > 0 stops runs whose eps_RMS provably
    exceeds it), and the controller ("none" open loop, "arc" the feedback of issue 16 with the
    rover's [controller] gains, or with each run's own where the space sweeps gains)."""

    radius_m: float
    space: ParameterSpace = field(default_factory=ParameterSpace)
    samples: int = 8000
    seed: int = 0
    rover: RoverSpec = field(default_factory=RoverSpec)
    medium: Medium = PRESETS["quartz_sand"]
    model: str = "drfm"
    dt_s: float = DEFAULT_INTEGRATION.dt_s
    duration_s: float | None = None
    ref_rpm: float = 6.0
    dynamic: bool = True
    prune_eps_m: float = 0.0
    quadrature: str = DEFAULT_QUADRATURE
    contact_filter_s: float = DEFAULT_INTEGRATION.contact_filter_s
    integrator: str = DEFAULT_INTEGRATION.integrator
    jacobian_every: int = DEFAULT_INTEGRATION.jacobian_every
    jacobian_mesh: str = DEFAULT_INTEGRATION.jacobian_mesh
    controller: str = "none"

    def __post_init__(self):
        ArcTask(self.radius_m)  # validates the radius
        if self.controller != "none":
            self.rover.controller.period_steps(self.dt_s)  # a control period of whole steps
        elif self.space.gains:
            raise InputError(f"--range {self.space.gain_columns[0]}: sweeping a gain needs --controller arc "
                             "(open loop reads no gain)")
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples <= 0:
            raise InputError(f"--samples must be a positive whole number, got {self.samples!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"--seed must be a non-negative whole number, got {self.seed!r}")
        if not (math.isfinite(self.ref_rpm) and self.ref_rpm > 0):
            raise InputError(f"--ref-rpm must be positive, got {self.ref_rpm:g}")
        self.settings()  # validates dt, duration, the model and the pruning threshold
        # the design's extreme commands pass the check every run's command passes, up front
        r = self.space.ranges
        ratios = tuple(r[name][1] for name in ("ratio_fr", "ratio_rl", "ratio_rr"))
        for end in (0, 1):
            steer = (r["steer_fl_deg"][end], r["steer_fr_deg"][end]) if self.space.strategy == "fs" else (0.0, 0.0)
            Command.from_ratios(steer, ratios, self.ref_rpm).check(self.rover, self.space.allow_out_of_range)
        if self.duration_s is None:  # the default T_max, the same for every run (the FL wheel runs at ref_rpm)
            default_duration_s(self.task(), Command(wheel_rpm=(self.ref_rpm,) * 4), self.rover.wheel_radius_m)

    def settings(self):
        return SimulationSettings(dt_s=self.dt_s, duration_s=self.duration_s, model=self.model,
                                  dynamic=self.dynamic, prune_eps_m=self.prune_eps_m, quadrature=self.quadrature,
                                  contact_filter_s=self.contact_filter_s, integrator=self.integrator,
                                  jacobian_every=self.jacobian_every, jacobian_mesh=self.jacobian_mesh,
                                  controller=self.controller)

    def task(self):
        return ArcTask(self.radius_m)

    def identity(self):
        """The sweep as plain JSON: what the manifest stores and the config hash covers. The
        number of runs is left out (the manifest's "runs" holds the design's length): a
        design's first runs are the same whatever its length, so one sweep may grow. The sharp
        leading rule, the centroid quadrature (:data:`~sandsteer.force.QUADRATURE_BEFORE`, the
        default before the clipped one, which is written) and the study's integration
        (semi-implicit Euler, the 10 ms contact filter: :data:`~sandsteer.rover.simulate.STUDY_INTEGRATION`, the only one
        before any was a choice) are written as absent keys, as in manifests made before, so
        that those sweeps keep their hash and resume; ``dt_s`` is always written. So is open loop
        (controller "none"), whose rover TOML also leaves out the [controller] gains it does not
        use."""
        identity = {
            "radius_m": self.radius_m,
            "space": self.space.to_dict(),
            "seed": self.seed,
            "rover_toml": self.rover.to_toml(controller=self.controller != "none", recorded=True),
            "medium_toml": _manifest_medium_toml(self.medium),
            "model": self.model,
            "dt_s": self.dt_s,
            "duration_s": self.duration_s,
            "ref_rpm": self.ref_rpm,
            "dynamic": self.dynamic,
            "prune_eps_m": self.prune_eps_m,
            # a mesh file is named by its path in the rover TOML: its content decides the runs
            "wheel_file_sha256": _file_digest(self.rover.wheel.path) if self.rover.wheel.kind == "file" else None,
        }
        if self.quadrature != QUADRATURE_BEFORE:
            identity["quadrature"] = self.quadrature
        for name in _INTEGRATION_FIELDS:
            if getattr(self, name) != getattr(STUDY_INTEGRATION, name):
                identity[name] = getattr(self, name)
        if self.controller != "none":
            identity["controller"] = self.controller
        return identity

    @classmethod
    def from_manifest(cls, manifest):
        """The configuration of a sweep folder's manifest, for all the runs of its design."""
        return cls.from_identity(manifest["identity"], samples=manifest.get("runs"))

    @classmethod
    def from_identity(cls, identity, samples=None):
        """The configuration an identity describes, for ``samples`` runs (None: the "samples"
        an older manifest's identity holds, else 1; a worker, which is handed its runs, needs
        no number)."""
        if samples is None:
            samples = identity.get("samples", 1) if isinstance(identity, dict) else 1
        try:
            # wheel keys a manifest predates read as what it ran
            rover = rover_from_dict(tomllib.loads(identity["rover_toml"]), where="manifest rover", recorded=True)
            medium_data = tomllib.loads(identity["medium_toml"])
            # a manifest written before the leading ramp existed ran the sharp rule
            medium_data.setdefault("leading_ramp_deg", 0.0)
            medium = medium_from_dict(medium_data, where="manifest medium")
            return cls(radius_m=identity["radius_m"], space=ParameterSpace.from_dict(identity["space"]),
                       samples=samples, seed=identity["seed"], rover=rover, medium=medium,
                       model=identity["model"], dt_s=identity["dt_s"], duration_s=identity["duration_s"],
                       ref_rpm=identity["ref_rpm"], dynamic=identity["dynamic"],
                       prune_eps_m=identity["prune_eps_m"],
                       # a manifest written before the quadrature was a choice used the centroid rule
                       quadrature=identity.get("quadrature", QUADRATURE_BEFORE),
                       # nor was the integration, which was the study's
                       # nor the controller: open loop
                       controller=identity.get("controller", "none"),
                       **{name: identity.get(name, getattr(STUDY_INTEGRATION, name)) for name in _INTEGRATION_FIELDS})
        except (KeyError, TypeError, AttributeError, ValueError, tomllib.TOMLDecodeError) as exc:
            raise InputError(f"sweep manifest: incomplete or malformed ({' '.join(str(exc).split())})") from None

    def design(self):
        return sobol_design(self.space, self.samples, self.seed)

    def command(self, params):
        """The command of one design row: params = the five parameters (PARAMETERS order; the
        swept gains that may follow them are the rover's, :meth:`rover_for`)."""
        steer = (float(params[0]), float(params[1]))
        return Command.from_ratios(steer, tuple(float(p) for p in params[2:5]), self.ref_rpm)

    def rover_for(self, values):
        """The rover one design row runs: ``values`` in ``space.columns`` order, the five
        parameters and then the swept gains, which replace the rover's [controller] gains of
        those names. Without swept gains it is :attr:`rover` itself."""
        gains = self.space.gains_of(values)
        if not gains:
            return self.rover
        return dataclasses.replace(self.rover, controller=dataclasses.replace(self.rover.controller, **gains))


#: Integration choices an identity holds only when they differ from the study's (the only
#: integration of the manifests made before these were choices).
_INTEGRATION_FIELDS = ("contact_filter_s", "integrator", "jacobian_every", "jacobian_mesh")


def _manifest_medium_toml(medium):
    """The medium's TOML as a manifest stores it: without ``leading_ramp_deg`` when it is 0 (the
    sharp rule, which :meth:`SweepConfig.from_identity` reads for a missing key)."""
    text = medium.to_toml()
    if medium.leading_ramp_deg == 0.0:
        text = text.replace("leading_ramp_deg = 0.0\n", "")
    return text


def _file_digest(path):
    import hashlib

    try:
        with open(path, "rb") as file:
            return hashlib.sha256(file.read()).hexdigest()
    except OSError as exc:
        raise InputError(f"mesh file {path}: cannot be read ({exc.strerror})") from None
