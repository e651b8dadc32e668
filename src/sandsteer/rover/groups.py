"""The study's configurations G1..G6 (SPEC §7), in a module of their own so that the command
line can check a group's name without importing the simulator."""

#: The study's configurations (SPEC §7): radius [m], steering FL/FR [deg], speeds FL FR RL RR [RPM].
GROUPS = {
    "G1": (0.45, (7.0, 12.0), (6.0, 7.2, 5.4, 7.2)),
    "G2": (0.45, (0.0, 0.0), (6.0, 7.8, 4.8, 7.2)),
    "G3": (0.60, (7.0, 12.0), (6.0, 7.2, 4.8, 7.2)),
    "G4": (0.60, (0.0, 0.0), (6.0, 7.2, 3.6, 6.6)),
    "G5": (0.90, (4.0, 13.0), (6.0, 6.0, 3.6, 7.2)),
    "G6": (0.90, (0.0, 0.0), (6.0, 7.2, 3.0, 6.6)),
}
