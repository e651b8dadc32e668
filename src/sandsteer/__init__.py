"""sandsteer: wheel-sand forces on rover wheel meshes, and the steering of rovers on sand."""

__version__ = "0.1.0"
