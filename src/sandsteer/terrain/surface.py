"""The sand surface (SPEC §1): flat at Z = 0 for now, behind one small interface so that a
height field can replace it later."""

from dataclasses import dataclass


@dataclass(frozen=True)
class FlatSurface:
    """The undisturbed surface as the plane Z = height_m [m]."""

    height_m: float = 0.0

    def height_at(self, x_m, y_m):
        """Surface height [m] at a horizontal position."""
        return self.height_m
