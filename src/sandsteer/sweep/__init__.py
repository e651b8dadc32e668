"""Steering sweeps (SPEC §7, Algorithm 1): parameter space and Sobol design, execution over
every core, and the resumable results store."""
