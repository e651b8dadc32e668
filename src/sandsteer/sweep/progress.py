"""A sweep's progress on stderr: runs done, rate and ETA."""

import sys
import time


class Progress:
    """Runs done, rate and ETA on stderr: one updating line on a terminal, a plain line every
    ``every_s`` seconds otherwise."""

    def __init__(self, total, done=0, stream=None, every_s=10.0):
        self.stream = stream or sys.stderr
        self.total = total
        self.start_done = done
        self.done = done
        self.start = time.perf_counter()
        self.last = self.start
        self.shown = None
        self.every_s = every_s
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def update(self, n, final=False):
        self.done += n
        now = time.perf_counter()
        if not (final or self.tty or now - self.last >= self.every_s):
            return
        if final and self.shown == self.done and not self.tty:
            return  # the last periodic line already said it
        self.last = now
        self.shown = self.done
        new = self.done - self.start_done
        elapsed = now - self.start
        rate = new / elapsed * 60.0 if elapsed > 0 else 0.0
        left = self.total - self.done
        eta = f"{left / rate:.1f} min" if rate > 0 else "?"
        line = f"sweep: {self.done}/{self.total} runs, {rate:.1f} runs/min, ETA {eta}"
        if self.tty:
            self.stream.write("\r" + line + ("\n" if final else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
