"""Physical constants of the kernels, defined once for the whole package.

The layers above import them from here (``terrain.media`` for the lithostatic scale of §4.4,
``rover.simulate`` for the weight); numba is not imported by this module.
"""

#: Gravitational acceleration [m/s^2], SPEC §5: g = [0, 0, -9.81] in the world frame I.
GRAVITY_M_S2 = 9.81
