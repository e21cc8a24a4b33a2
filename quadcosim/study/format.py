"""Numbers, tables and run outcomes as the study report prints them (shared by the findings, figures and rendering)."""

from __future__ import annotations

import math
from typing import Any


def fmt(x: Any, digits: int = 4) -> str:
    """A number as the report prints it: `digits` significant digits; '-' for missing."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if not math.isfinite(x):
        return str(x)
    if x == 0:
        return "0"
    if abs(x) >= 1e5 or abs(x) < 1e-3:
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def _cell(c: Any) -> str:
    return (c if isinstance(c, str) else fmt(c)).replace("|", "\\|")


def table(header: list[str], rows: list[list[Any]]) -> str:
    """A Markdown pipe table; numbers through fmt(), pipes inside cells escaped."""
    out = ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        out.append("| " + " | ".join(_cell(c) for c in r) + " |")
    return "\n".join(out)


NUMBERS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


def count(n: int) -> str:
    """A small count as a word (five), a larger one in digits."""
    return NUMBERS[n] if 0 <= n < len(NUMBERS) else str(n)


def pct(x: float) -> str:
    return f"{100.0 * x:.1f} %"


def ranking(values: dict[str, float]) -> list[str]:
    """The keys from the smallest value to the largest."""
    return [k for k, _ in sorted(values.items(), key=lambda kv: kv[1])]


def sig(run: dict, window: str, axis: str, key: str = "sigma_e_deg") -> float | None:
    """A tracking metric of a run (tables.json) for a window and axis; None if the run has none."""
    try:
        return run["tracking"][window][axis][key]
    except (KeyError, TypeError):
        return None


def outcome(run: dict) -> str:
    if "crash" in run:
        return f"crashed: {run['crash']}"
    if run.get("completed"):
        return "completed"
    return f"stopped at t = {fmt(run.get('stop_time_s'))} s"


def log_message(run: dict) -> str:
    """The first FMU error message of a run that stopped (else its error)."""
    msgs = run.get("fmu_log_errors") or []
    if not msgs:
        return run.get("error") or ""
    return msgs[0]
