"""What a run shows while the solver works: batches, then the landing, then the settling to S_c, each
with its steps and an estimate, read from the deck's own SIEVEPACK lines and thermo rows.

On a terminal each phase is a bar; elsewhere (a log file, a pipe, a calibration cell run beside
another) it is one line per phase, with ``label`` in front; ``mode = "off"`` shows nothing (--quiet).
The estimate of the settling is where the line through log S_c of the last checks meets the
threshold; until two checks fall it is not given.
"""
from __future__ import annotations

import math
import sys
import time

from tqdm import tqdm

from postproc.logparse import BATCH_RE, CHECK_RE, WAIT_RE

DEPOSITED = "SIEVEPACK DEPOSITED"
STABLE = "SIEVEPACK STABLE"
FIT_CHECKS = 5  # checks the settling estimate is fitted to


def settling_estimate(checks: list[tuple[int, float]], threshold: float) -> int | None:
    """Steps still to go until S_c reaches ``threshold``, from the last FIT_CHECKS (step, S_c) checks:
    the least-squares line through log S_c against step, or None while S_c does not fall."""
    pts = [(s, math.log(sc)) for s, sc in checks[-FIT_CHECKS:] if sc > 0 and math.isfinite(sc)]
    if len(pts) < 2:
        return None
    n = len(pts)
    ms = sum(s for s, _ in pts) / n
    ml = sum(v for _, v in pts) / n
    var = sum((s - ms) ** 2 for s, _ in pts)
    slope = sum((s - ms) * (v - ml) for s, v in pts) / var if var > 0 else 0.0
    if slope >= 0:
        return None
    last_step, last_log = pts[-1]
    return max(0, int(math.ceil((math.log(threshold) - last_log) / slope)))


class RunProgress:
    """Feed it the solver's output lines (``line``), then ``close``. ``mode``: "auto" (bars on a terminal,
    else lines), "bars", "lines" or "off"."""

    def __init__(self, plan: dict, mode: str = "auto", label: str = "", stream=None):
        self.stream = stream or sys.stderr
        if mode == "auto":
            mode = "bars" if getattr(self.stream, "isatty", lambda: False)() else "lines"
        self.mode, self.label = mode, (label + ": " if label else "")
        self.n_batches = plan["n_batches"]
        self.landing_start = plan["n_batches"] * plan["interval_steps"]
        self.fall_steps = plan["fall_steps"]
        self.threshold = plan["stability_threshold"]
        self.check_every = plan["check_every"]
        self.phase, self.bar, self.checks, self.waited = "batches", None, [], set()
        # the landing's steps count from the last batch's end: waits before a batch move it later
        self.wait_steps = (plan.get("ins") or {}).get("wait_steps") or 0
        self.t0 = self.t_phase = time.perf_counter()
        self.step = 0
        if self.mode == "bars":
            self.bar = tqdm(total=self.n_batches, desc=f"{self.label}batches", unit="batch", leave=False,
                            mininterval=1.0, file=self.stream)

    def _say(self, text: str) -> None:
        if self.mode == "lines":
            print(f"{self.label}{text}", file=self.stream, flush=True)

    def _rate(self) -> float | None:
        dt = time.perf_counter() - self.t0
        return self.step / dt if dt > 0 and self.step > 0 else None

    def _next_phase(self, phase: str, total: int | None, unit: str = "step") -> None:
        took = time.perf_counter() - self.t_phase
        self._say(f"{self.phase} done at step {self.step} ({took:.0f} s)")
        if self.bar is not None:
            self.bar.close()
            self.bar = tqdm(total=total, desc=f"{self.label}{phase}", unit=unit, leave=False, mininterval=1.0,
                            file=self.stream)
        self.phase, self.t_phase = phase, time.perf_counter()

    def line(self, text: str) -> None:
        if self.mode == "off":
            return
        if m := BATCH_RE.match(text):
            b = int(m.group(1))
            self.step = b * (self.landing_start // max(self.n_batches, 1))
            if self.bar is not None:
                self.bar.update(b - self.bar.n)
            if b == self.n_batches:
                self._next_phase("landing", self.fall_steps)
        elif m := WAIT_RE.match(text):
            b, top = int(m.group(1)), float(m.group(2))
            self.landing_start += self.wait_steps
            status = f"batch {b} waits for a sphere thrown up to {top:.3g} m to come down"
            if self.bar is not None:
                self.bar.set_postfix_str(status, refresh=False)
            elif b not in self.waited:  # one line per batch that waits
                self._say(status)
            self.waited.add(b)
        elif m := CHECK_RE.match(text):
            step, sc = int(m.group(1)), float(m.group(2))
            if self.phase == "landing":  # the first check comes one check interval into the settling
                self.step = step - self.check_every
                self._next_phase("settling", None, unit="check")
            self.step = step
            self.checks.append((self.step, sc))
            left = settling_estimate(self.checks, self.threshold)
            rate = self._rate()
            eta = "" if left is None else f", about {left} steps" + (f" ({left / rate:.0f} s)" if rate else "") + " to go"
            status = f"step {self.step}, S_c {sc:.3g} (stop at {self.threshold:g}){eta}"
            if self.bar is not None:
                self.bar.update(1)
                self.bar.set_postfix_str(status, refresh=False)
            elif len(self.checks) % 10 == 1:  # a line now and then: a settling can take hundreds of checks
                self._say(f"settling: {status}")
        elif text.startswith(DEPOSITED):
            self.checks = []
            self._next_phase("settling with its own friction", None, unit="check")
        elif text.startswith(STABLE):
            self._say(f"{self.phase}: S_c at or below {self.threshold:g} at step {self.step}")
        elif self.phase == "landing":
            parts = text.split()
            if parts and parts[0].isdigit():
                self.step = int(parts[0])
                if self.bar is not None:
                    self.bar.update(max(0, min(self.step - self.landing_start, self.fall_steps) - self.bar.n))

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
