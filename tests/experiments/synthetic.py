"""Synthetic trial logs made from simulations (SPEC §8 rates: pose 100 Hz, current 1,000 Hz)."""

import math

import numpy as np

from sandsteer.rover.simulate import (
    Command,
    SimulationSettings,
    prepare_wheels,
    simulate,
)
from sandsteer.rover.spec import rover_from_dict
from sandsteer.task import ArcTask

#: The default rover with a coarse spiral wheel (4 mm segments, 4 slices), as the CLI tests use.
COARSE_WHEEL = {"type": "spiral", "segment_mm": 4.0, "slices": 4}
COARSE_ROVER_TOML = '[wheel]\ntype = "spiral"\nsegment_mm = 4.0\nslices = 4\n'
POSE_NOISE_M = 1e-4      # motion capture, SPEC §8
CURRENT_NOISE_A = 0.01   # current recorder, SPEC §8


def coarse_rover(motor=None):
    data = {"wheel": dict(COARSE_WHEEL)}
    if motor:
        data["motor"] = dict(motor)
    return rover_from_dict(data)


def simulate_trial(rover, medium, steer_deg, rpm, radius_m, duration_s, wheels=None):
    """A fixed-duration run of the default integration sampled at every step (200 Hz at 5 ms),
    so the current can be resampled to 1 kHz without losing the energy the kernel integrates."""
    settings = SimulationSettings(duration_s=duration_s, stop_at_sector=False,
                                  sample_hz=1.0 / SimulationSettings.dt_s)
    return simulate(rover, medium, Command(steer_deg, rpm), ArcTask(radius_m), settings,
                    wheels=wheels or prepare_wheels(rover))


def pose_and_current(result, rng, pose_noise_m=POSE_NOISE_M, current_noise_a=CURRENT_NOISE_A, t0_s=0.0,
                     rotation_rad=0.0, offset_m=(0.0, 0.0)):
    """(pose columns t, x, y, yaw at 100 Hz; current columns t, current at 1 kHz) in SI, the
    pose optionally turned by rotation_rad and moved by offset_m (an arbitrary capture frame),
    with Gaussian noise; both clocks start at t0_s."""
    tr = result.trajectory
    t = tr["time_s"]
    end = t[-1]
    t_pose = np.arange(0.0, end + 1e-9, 0.01)
    x = np.interp(t_pose, t, tr["x_m"])
    y = np.interp(t_pose, t, tr["y_m"])
    yaw = np.interp(t_pose, t, tr["heading_rad"])
    c, s = math.cos(rotation_rad), math.sin(rotation_rad)
    X = c * x - s * y + offset_m[0] + rng.normal(0.0, pose_noise_m, len(t_pose))
    Y = s * x + c * y + offset_m[1] + rng.normal(0.0, pose_noise_m, len(t_pose))
    t_cur = np.arange(0.0, end + 1e-9, 0.001)
    current = np.interp(t_cur, t, tr["supply_current_A"]) + rng.normal(0.0, current_noise_a, len(t_cur))
    pose = {"t": t_pose + t0_s, "x": X, "y": Y, "yaw": yaw + rotation_rad}
    return pose, {"t": t_cur + t0_s, "current": current}


def write_csv(path, columns, header=None, scale=None, fmt="%.9g"):
    """Write columns (name -> array) as CSV with the given header names, each column multiplied
    by scale[name] (e.g. 1000 for mm)."""
    names = list(columns)
    header = header or names
    scale = scale or {}
    data = np.column_stack([np.asarray(columns[n]) * scale.get(n, 1.0) for n in names])
    np.savetxt(path, data, delimiter=",", header=",".join(header), comments="", fmt=fmt)
    return path
