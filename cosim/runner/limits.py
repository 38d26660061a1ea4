"""The size of a run, estimated before it starts, and the limits of a sensible run
(interpretation C6): beyond them a run is refused with its numbers unless the user says
--allow-large. 1e7 macro steps are about an hour at the measured speed; below 1 us a step is
far outside anything validated (and delay lines hold delay / step samples)."""
from __future__ import annotations

import math
from dataclasses import dataclass

MAX_STEPS, MIN_STEP = 1e7, 1e-6
MAX_MEMORY, MAX_DISK = 2 * 2 ** 30, 4 * 2 ** 30      # bytes: recorded series in memory, results.csv
CSV_BYTES_PER_VALUE = 13
COUNTABLE_STEPS = 2 ** 53                            # beyond, not even --allow-large: steps cannot be counted


def estimate(duration: float, step: float, output_interval: float, columns: int) -> dict:
    """Macro steps, recorded rows (the sample at t = 0 included), bytes in memory and on disk."""
    steps, rows = duration / step, duration / output_interval + 1
    return {"steps": steps, "rows": math.ceil(min(rows, 2 ** 62) - 1e-9), "memory_bytes": rows * columns * 8,
            "disk_bytes": rows * columns * CSV_BYTES_PER_VALUE}


def problems(size: dict, step: float) -> list[str]:
    """What makes a run of this size absurd, in words with its numbers; [] if nothing."""
    found = []
    if step < MIN_STEP:
        found.append(f"a macro step of {step:g} s is below {MIN_STEP:g} s")
    if size["steps"] > MAX_STEPS:
        found.append(f"{size['steps']:.3g} macro steps exceed {MAX_STEPS:.0e}")
    if size["memory_bytes"] > MAX_MEMORY:
        found.append(f"{size['rows']:.3g} rows need about {size['memory_bytes'] / 2 ** 30:.3g} GiB in memory "
                     f"(limit {MAX_MEMORY / 2 ** 30:g} GiB)")
    elif size["disk_bytes"] > MAX_DISK:
        found.append(f"{size['rows']:.3g} rows need about {size['disk_bytes'] / 2 ** 30:.3g} GiB on disk "
                     f"(limit {MAX_DISK / 2 ** 30:g} GiB)")
    return found


@dataclass(frozen=True)
class Assessment:
    """The size of a run and what is wrong with it, for the caller to blame in its own words."""
    size: dict                  # estimate(...)
    countable: bool             # False: more macro steps than a float counts exactly (not even --allow-large)
    problems: list              # problems(...), [] when allow_large


def assess(duration: float, step: float, output_interval: float, columns: int,
           allow_large: bool = False) -> Assessment:
    """The one size check of a run before it starts (scenarios and cosim simulate alike)."""
    size = estimate(duration, step, output_interval, columns)
    return Assessment(size, size["steps"] <= COUNTABLE_STEPS, [] if allow_large else problems(size, step))
