"""The summary of a comparison: one :class:`PlannerSummary` row per planner (success with its
Wilson interval, medians of times, lengths, duration, clearance, jerk), the medians over the
tasks every planner solved with paired tests against :data:`REFERENCE_PLANNER`, and their text
tables. Times in s (ms in the tables, marked), lengths in rad and m, clearance in m (mm in the
table).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planning.compare.records import Comparison


@dataclass
class PlannerSummary:
    """One row of the comparison table. Medians are over successful trials, planning-time
    statistics over all trials."""

    planner: str
    trials: int
    successes: int
    plan_time_median: float
    plan_time_p95: float
    joint_path_length: float
    tcp_path_length: float
    duration: float
    min_clearance: float
    rms_jerk: float
    ik_calls: float
    collision_checks: float
    failures: dict[str, int]  # FailureKind value -> count
    total_time_median: float = float("nan")  # IK + planning + shortcut + timing + certificate, median of successes (s)
    certified: int = 0  # trials whose final trajectory the certificate proved collision-free
    timed: int = 0  # trials that reached the certificate (a trajectory was timed)
    fallbacks: int = 0  # trials in which a hybrid planner's classical fallback ran
    failure_examples: dict[str, str] = field(default_factory=dict)  # FailureKind value -> first message

    @property
    def success_rate(self) -> float:
        return self.successes / self.trials if self.trials else 0.0

    @property
    def success_interval(self) -> tuple[float, float]:
        """95 % Wilson score interval of the success rate."""
        return wilson_interval(self.successes, self.trials)


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (default 95 %) of a success rate ``successes / trials``: unlike the
    normal approximation it stays inside [0, 1] and is sensible at 0 % and 100 %."""
    if trials <= 0:
        return 0.0, 1.0
    p = successes / trials
    denom = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * np.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


#: The planner the paired tests compare every other planner with.
REFERENCE_PLANNER = "rrtconnect"


@dataclass
class CommonMedians:
    """Medians of one planner over the tasks that every planner of the run that solved any
    solved, and the p-values of Wilcoxon signed-rank tests of its planning time and duration
    against :data:`REFERENCE_PLANNER` on those tasks (NaN for the reference itself, when the
    reference is not in the run or solved nothing, or when the test cannot be made: fewer than
    2 tasks, or all differences zero). A planner that solved no task is left out of the pairing
    (``paired`` False, its medians NaN), so that one planner at 0 % does not empty the block."""

    planner: str
    tasks: int
    plan_time: float
    duration: float
    joint_path_length: float
    tcp_path_length: float
    plan_time_p: float = float("nan")
    duration_p: float = float("nan")
    paired: bool = True


def _wilcoxon_p(x: list[float], y: list[float]) -> float:
    from scipy.stats import wilcoxon

    d = np.asarray(x) - np.asarray(y)
    if len(d) < 2 or not np.any(np.abs(d) > 1e-12):
        return float("nan")
    return float(wilcoxon(x, y).pvalue)


def common_task_medians(comparison: Comparison) -> list[CommonMedians]:
    """Per planner, medians over the trials every planner that ran and solved any solved: the
    like-for-like comparison (per-planner medians each cover a different, easier or harder, set
    of tasks). Planners that solved nothing get an unpaired row."""
    names = list(dict.fromkeys(r.planner for r in comparison.records))
    solved = {n: {r.trial for r in comparison.records if r.planner == n and r.success} for n in names}
    paired = [n for n in names if solved[n]]
    common = set.intersection(*(solved[n] for n in paired)) if paired else set()
    by = {n: sorted((r for r in comparison.records if r.planner == n and r.trial in common), key=lambda r: r.trial) for n in paired}
    ref = by.get(REFERENCE_PLANNER)
    out = []
    nan = float("nan")
    for n in names:
        if n not in by:
            out.append(CommonMedians(n, 0, nan, nan, nan, nan, paired=False))
            continue
        recs = by[n]
        row = CommonMedians(
            n,
            len(common),
            _median([r.planning_time for r in recs]),
            _median([r.duration for r in recs]),
            _median([r.joint_path_length for r in recs]),
            _median([r.tcp_path_length for r in recs]),
        )
        if ref is not None and n != REFERENCE_PLANNER:
            row.plan_time_p = _wilcoxon_p([r.planning_time for r in recs], [r.planning_time for r in ref])
            row.duration_p = _wilcoxon_p([r.duration for r in recs], [r.duration for r in ref])
        out.append(row)
    return out


def _median(values: list[float]) -> float:
    return float(np.median(values)) if values else float("nan")


def summarize(comparison: Comparison) -> list[PlannerSummary]:
    """One :class:`PlannerSummary` per planner that ran, in run order."""
    rows = []
    names = list(dict.fromkeys(r.planner for r in comparison.records))
    for name in names:
        recs = [r for r in comparison.records if r.planner == name]
        ok = [r for r in recs if r.success]
        times = [r.planning_time for r in recs if np.isfinite(r.planning_time)]
        failures: dict[str, int] = {}
        examples: dict[str, str] = {}
        for r in recs:
            if not r.success:
                failures[r.failure_kind] = failures.get(r.failure_kind, 0) + 1
                examples.setdefault(r.failure_kind, r.failure)
        rows.append(
            PlannerSummary(
                planner=name,
                trials=len(recs),
                successes=len(ok),
                plan_time_median=_median(times),
                plan_time_p95=float(np.percentile(times, 95)) if times else float("nan"),
                joint_path_length=_median([r.joint_path_length for r in ok]),
                tcp_path_length=_median([r.tcp_path_length for r in ok]),
                duration=_median([r.duration for r in ok]),
                min_clearance=_median([r.min_clearance for r in ok]),
                rms_jerk=_median([r.rms_jerk for r in ok]),
                ik_calls=_median([float(r.ik_calls) for r in recs]),
                collision_checks=_median([float(r.collision_checks) for r in recs]),
                failures=failures,
                total_time_median=_median([r.total_time for r in ok]),
                fallbacks=sum(1 for r in recs if r.fallback is True),
                certified=sum(1 for r in recs if r.certified),
                timed=sum(1 for r in recs if r.certificate_queries > 0),
                failure_examples=examples,
            )
        )
    return rows


TABLE_COLUMNS = [
    ("planner", "planner"),
    ("success", "success rate (successes/trials) [95 % Wilson interval, %]"),
    ("plan ms med", "planning time, median over all trials (ms)"),
    ("plan ms p95", "planning time, 95th percentile (ms)"),
    ("total ms", "time to a certified trajectory: goal IK + planning + shortcutting + timing + certificate, median of successes (ms)"),
    ("certified", "trajectories proven collision-free / trajectories timed (every success is one of them)"),
    ("joint rad", "joint-space path length, median of successes (rad)"),
    ("TCP m", "TCP path length, median (m)"),
    ("dur s", "trajectory duration under the run's timing (TOPP-RA, or TOPP-RA then Ruckig), median (s)"),
    ("clear mm", "minimum clearance along the trajectory, median (mm)"),
    ("jerk", "RMS jerk, median (rad/s^3); lower is smoother"),
    ("IK", "IK solver calls, median"),
    ("checks", "collision checks while planning, median"),
]


def format_table(rows: list[PlannerSummary], unavailable: dict[str, str] | None = None) -> str:
    """The comparison table as fixed-width text, with unavailable planners listed below it."""

    def f(x: float, scale: float = 1.0, digits: int = 2) -> str:
        return "-" if not np.isfinite(x) else f"{x * scale:.{digits}f}"

    header = [c[0] for c in TABLE_COLUMNS]
    body = [
        [
            r.planner,
            f"{100 * r.success_rate:.0f}% ({r.successes}/{r.trials}) [{100 * r.success_interval[0]:.0f}-{100 * r.success_interval[1]:.0f}]",
            f(r.plan_time_median, 1e3, 1),
            f(r.plan_time_p95, 1e3, 1),
            f(r.total_time_median, 1e3, 1),
            f"{r.certified}/{r.timed}",
            f(r.joint_path_length),
            f(r.tcp_path_length),
            f(r.duration),
            f(r.min_clearance, 1e3, 0),
            f(r.rms_jerk, 1.0, 1),
            f(r.ik_calls, 1.0, 0),
            f(r.collision_checks, 1.0, 0),
        ]
        for r in rows
    ]
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) if i == 0 else h.rjust(w) for i, (h, w) in enumerate(zip(header, widths)))]
    lines.append("  ".join("-" * w for w in widths))
    for b in body:
        lines.append("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(b, widths))))
    for r in rows:
        if r.fallbacks:
            lines.append(f"  {r.planner}: its fallback ran in {r.fallbacks} of {r.trials} trials")
        for kind, n in sorted(r.failures.items(), key=lambda kv: -kv[1]):
            example = r.failure_examples.get(kind, "")
            lines.append(f"  {r.planner}: {n} failed: {kind}" + (f" (e.g. {example[:90]})" if example else ""))
    for name, reason in (unavailable or {}).items():
        lines.append(f"  {name}: not run: {reason}")
    return "\n".join(lines)


def format_common_medians(rows: list[CommonMedians]) -> str:
    """One line per paired planner: medians over the tasks every planner that solved any
    solved; the planners left out (solved none) and whether a paired test was made, said."""
    paired = [r for r in rows if r.paired]
    left_out = [r.planner for r in rows if not r.paired]
    unpaired = f" ({', '.join(left_out)} solved none and {'is' if len(left_out) == 1 else 'are'} left out)" if left_out else ""
    if not paired or paired[0].tasks == 0:
        return f"no task was solved by every planner{unpaired}"
    names = [r.planner for r in paired]
    if REFERENCE_PLANNER in names:
        test = f"; Wilcoxon p against {REFERENCE_PLANNER} (plan time, duration)"
    elif REFERENCE_PLANNER in left_out:
        test = f"; no paired test: {REFERENCE_PLANNER}, the reference, solved none"
    else:
        test = f"; no paired test: {REFERENCE_PLANNER}, the reference, is not in this run"
    lines = [f"medians over the {paired[0].tasks} tasks every planner solved{unpaired}: plan ms, dur s, joint rad, TCP m{test}"]
    w = max(len(r.planner) for r in paired)

    def p(x: float) -> str:
        return "-" if not np.isfinite(x) else f"{x:.3g}"

    for r in paired:
        tail = f"   p {p(r.plan_time_p):>7s}  {p(r.duration_p):>7s}" if REFERENCE_PLANNER in names else ""
        lines.append(
            f"  {r.planner.ljust(w)}  {1e3 * r.plan_time:8.1f}  {r.duration:6.2f}  {r.joint_path_length:6.2f}  {r.tcp_path_length:5.2f}{tail}"
        )
    return "\n".join(lines)
