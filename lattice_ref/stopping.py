"""The post-peak stop rule shared by both engines.

A run stops once the load force has stayed below ``fraction`` x its peak while the load point
moved by at least ``max(window, u_peak)`` (u_peak: the displacement at the peak). The window
keeps the rule from firing on the oscillations that follow the impact at the start of a fast
run; both engines use window = u_end / 10 by default (STOP_WINDOW_FRACTION)."""
from __future__ import annotations

import dataclasses

STOP_WINDOW_FRACTION = 0.1


@dataclasses.dataclass
class PostPeakStop:
    fraction: float            # (0, 1)
    window: float              # m
    peak: float = 0.0
    disp_at_peak: float = 0.0
    below_from: float | None = None   # displacement since which force < fraction x peak
    reason: str | None = None

    def __post_init__(self):
        if not 0 < self.fraction < 1:
            raise ValueError(f"stop fraction must lie in (0, 1), got {self.fraction:g}")
        if not self.window >= 0:
            raise ValueError(f"stop window must be >= 0 m, got {self.window:g}")

    def update(self, disp: float, force: float) -> bool:
        """Take one recorded (displacement, force) pair; True once the run should stop."""
        if force > self.peak:
            self.peak, self.disp_at_peak = force, disp
        if force >= self.fraction * self.peak:
            self.below_from = None
        elif self.below_from is None:
            self.below_from = disp
        if self.below_from is not None and \
                disp - self.below_from >= max(self.disp_at_peak, self.window):
            self.reason = (f"load force below {self.fraction:g} x peak over "
                           f"{1e3 * (disp - self.below_from):.4g} mm")
        return self.reason is not None
