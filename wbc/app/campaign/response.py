"""What bounded a trial's answer to its push, as text.

Reads the columns :func:`~wbc.simulation.metrics.push_response` adds to a
pushed trial's outcome (:data:`~wbc.simulation.metrics.RESPONSE_KEYS`):
the step adapter's record and the joints at their torque limits.
"""

from __future__ import annotations

import math
from typing import Any

#: Step rules by name in the limits' text.
RULE_NAMES = {"reach": "the recovery reach", "crossing": "no crossing",
              "separation": "the feet's separation",
              "overlap": "the soles' overlap", "swing_length": "swing length",
              "max_swing_speed": "the swing speed limit",
              "terrain": "the terrain", "rise": "step rise",
              "drop": "step drop"}


def response(row: dict[str, Any]) -> str:
    """What bounded one trial's answer to its push, as text.

    Its first adapted step (swing time, the shortest allowed or not), the
    first step whose whole shift no timing allowed (the length asked, how
    much of it was cut and by which rule), and the leg joints at their
    torque limit while the push acts and just after
    (:func:`~wbc.simulation.metrics.push_response`).
    """
    parts = []
    swing = finite_or_none(row.get("first_step_swing"))
    if swing is None:
        parts.append("no step adapted")
    else:
        parts.append(f"first step in {swing:.2f} s"
                     + (" (the shortest swing)"
                        if row.get("first_step_shortest") else ""))
    cut = finite_or_none(row.get("step_cut"))
    if cut is not None:
        rule = str(row.get("step_cut_rule") or "")
        parts.append(
            f"a {row['step_cut_asked']:.2f} m step asked "
            f"{row['step_cut_time']:.2f} s after the push start, "
            f"{cut:.2f} m of it refused by {RULE_NAMES.get(rule, rule)}")
    legs = str(row.get("torque_limited_legs") or "")
    share = finite_or_none(row.get("torque_limited_legs_share")) or 0.0
    if legs:
        parts.append(f"leg torque at the limit {share:.0%} of the response "
                     f"({legs.replace('_joint', '')})")
    else:
        parts.append("no leg joint at its torque limit")
    upper = str(row.get("torque_limited_upper") or "")
    if upper:
        parts.append(f"{len(upper.split(', '))} upper-body joints at theirs")
    return "; ".join(parts)


def recorded(row: dict[str, Any] | None) -> bool:
    """Whether a trial row holds its push response (push_response)."""
    return row is not None and row.get("torque_limited_legs_share") \
        is not None


def cause_tally(rows: list[dict[str, Any]]) -> str:
    """What bounded a set of trials (their :func:`response`), counted.

    Returns:
        Text such as ``"11; a step cut by the recovery reach in 8; the
        first step at the shortest swing in 3; no step adapted in 0; a leg
        joint at its torque limit in 9"``.
    """
    by_rule: dict[str, int] = {}
    for r in rows:
        if finite_or_none(r.get("step_cut")) is not None:
            rule = str(r.get("step_cut_rule") or "")
            by_rule[rule] = by_rule.get(rule, 0) + 1
    legs = sum(bool(r.get("torque_limited_legs")) for r in rows)
    short = sum(bool(r.get("first_step_shortest")) for r in rows)
    none = sum(finite_or_none(r.get("first_step_swing")) is None
               for r in rows)
    return (f"{len(rows)}; a step cut by "
            + (", ".join(f"{RULE_NAMES.get(k, k)} in {v}"
                         for k, v in sorted(by_rule.items())) or "no rule")
            + f"; the first step at the shortest swing in {short}; no step "
            f"adapted in {none}; a leg joint at its torque limit in {legs}")


def finite_or_none(x: Any) -> float | None:
    """``x`` as a finite float, or None (NaN, None, not a number)."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None
