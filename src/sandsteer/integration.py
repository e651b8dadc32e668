"""The integrations of the time loop (SPEC §5 "Step size"), as records light enough for the
command line to name their defaults without importing the kernels."""

from dataclasses import dataclass


@dataclass(frozen=True)
class Integration:
    """How the time loop advances (SPEC §5 "Step size"): the step dt_s [s], the time constant
    of the contact low-pass contact_filter_s [s] (0: raw contact), the velocity update
    (``rover.simulate.INTEGRATORS``) and, for the linearly implicit one, the steps between refreshes of
    the wrench's velocity Jacobian, and the mesh its probes evaluate (:data:`JACOBIAN_MESHES`)."""

    dt_s: float
    contact_filter_s: float
    integrator: str
    jacobian_every: int
    jacobian_mesh: str


#: Names of the velocity updates (``rover.simulate.INTEGRATORS`` maps them to the kernel's).
INTEGRATOR_NAMES = ("semi-implicit", "linearly-implicit")
#: Meshes the linearly implicit step's Jacobian probes may evaluate: "run" the run's own wheel
#: mesh, "coarse" the same built-in wheel at half its resolution each way
#: (``rover.simulate.probe_wheels``; a wheel from a mesh file keeps its own mesh) with the run's
#: quadrature, "coarse-centroid" that coarse mesh with the centroid rule (SPEC §4 step 3), the
#: cheaper one, wherever the probes are apart from the run's mesh (on the run's own mesh they
#: take its rule: their forward differences start from its wrench).
JACOBIAN_MESHES = ("run", "coarse", "coarse-centroid")

#: The default: linearly implicit Euler at 5 ms on the raw contact, the Jacobian refreshed every
#: 8 steps from probes of the coarse mesh with the centroid rule. Against the same runs at 0.25 ms with no remedy it
#: keeps G1-G6 (drfm), G3/G6 (rft3d) and a low-speed run within SPEC §5's tolerances, closer
#: than the study's integration (README "Simulating the rover" has the table), at about 0.4x its
#: cost per simulated second (tests/physics/test_rover.py; benchmarks/step_convergence.py,
#: step_cost.py).
DEFAULT_INTEGRATION = Integration(dt_s=0.005, contact_filter_s=0.0, integrator="linearly-implicit", jacobian_every=8,
                                  jacobian_mesh="coarse-centroid")
#: The study's integration: semi-implicit Euler at 2 ms behind a 10 ms one-pole low-pass on
#: the sand wrench (``--study-step``); sandsteer's default before the linearly implicit one. Its
#: jacobian_mesh "run" (unused by its update) is what the linearly implicit sweeps made before
#: the probes' mesh was a choice used: their manifests have no such key.
STUDY_INTEGRATION = Integration(dt_s=0.002, contact_filter_s=0.01, integrator="semi-implicit", jacobian_every=1,
                                jacobian_mesh="run")


def integration_with(base, study_step=None, dt_s=None, raw_contact=None, integrator=None, jacobian_every=None,
                     jacobian_mesh=None):
    """The integration that options given as flags or in a sweep file make of ``base`` (the
    default, or a resumed sweep's). None means not given. ``study_step`` True starts from
    :data:`STUDY_INTEGRATION`, False from :data:`DEFAULT_INTEGRATION`; ``raw_contact`` True
    removes the contact low-pass, False puts the study's 10 ms one back; the rest replace their
    field. Checked where it is used (``rover.simulate.SimulationSettings``)."""
    start = base if study_step is None else (STUDY_INTEGRATION if study_step else DEFAULT_INTEGRATION)
    if raw_contact is None:
        contact_filter_s = start.contact_filter_s
    else:
        contact_filter_s = 0.0 if raw_contact else STUDY_INTEGRATION.contact_filter_s
    return Integration(dt_s=start.dt_s if dt_s is None else float(dt_s), contact_filter_s=contact_filter_s,
                       integrator=start.integrator if integrator is None else integrator,
                       jacobian_every=start.jacobian_every if jacobian_every is None else jacobian_every,
                       jacobian_mesh=start.jacobian_mesh if jacobian_mesh is None else jacobian_mesh)
