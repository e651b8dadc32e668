"""The rover: its spec, motors and drive energy, and the simulation of a run."""
