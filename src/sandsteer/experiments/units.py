"""Units a trial log's time and length columns may be in, as factors to SI (a module of their
own: the command line offers them as choices without importing NumPy)."""

TIME_UNITS = {"s": 1.0, "ms": 1e-3}
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
