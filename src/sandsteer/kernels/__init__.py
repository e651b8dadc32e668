"""Numba kernels: arrays and floats in SI units, no records, no I/O (STYLE §1)."""
