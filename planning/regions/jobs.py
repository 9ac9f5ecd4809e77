"""What ``cell-regions`` does for one move, as library calls a notebook makes the same way:
grow its regions (resuming a growth under way, or skipping a complete one), certify the saved
ones again, or audit them. Each returns what happened; the caller prints it (the CLI's lines
are each outcome's ``line()``). Units: s, rad.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from planning.cell.fingerprint import stored_fingerprint
from planning.cell.model import Cell
from planning.regions.growth import grow_regions
from planning.regions.iris import (
    AUDIT_CHAIN_POINTS,
    RegionSet,
    audit_regions,
    certify_regions,
    domain_words,
    frozen_set_coverage,
    load_growth,
    load_regions,
    regions_path,
    save_regions,
)


class GrowthRefused(ValueError):
    """A growth that cannot go on as asked (the message says why and what to do)."""


def _coverage_words(starts: float, goals: float) -> str:
    return f"test set inside them: {100 * starts:.1f} % of starts, {100 * goals:.1f} % of goals"


@dataclass(frozen=True)
class AuditOutcome:
    """:func:`audit_move`'s result: the regions, the points sampled, the colliding ones by name."""

    segment: int
    regions: int
    points: int
    colliding: dict[str, int]

    def line(self) -> str:
        listed = ", ".join(f"{name}: {n}" for name, n in self.colliding.items()) or "none"
        return f"segment {self.segment}: {self.regions} regions, {self.points:,} points sampled, colliding: {listed}"


def audit_move(cell: Cell, segment: int, *, chains: int, seed: int) -> AuditOutcome:
    """Sample ``chains`` chains of :data:`planning.regions.iris.AUDIT_CHAIN_POINTS` points in each of
    the move's saved regions (checked against the cell's fingerprint) and count the colliding
    ones.

    Raises:
        FileNotFoundError, planning.regions.iris.RegionFileError, planning.cell.fingerprint.StaleArtifactError:
            no usable region file.
    """
    regions = load_regions(segment, cell.config.model_dir, fingerprint=cell.fingerprint)
    colliding = audit_regions(cell, segment, regions, chains=chains, seed=seed)
    return AuditOutcome(int(segment), len(regions), len(regions) * chains * AUDIT_CHAIN_POINTS, colliding)


@dataclass(frozen=True)
class CertifyOutcome:
    """:func:`certify_move`'s result: the regions certified again, the test set's share inside them, the file."""

    segment: int
    regions: int
    starts: float
    goals: float
    path: Path

    def line(self) -> str:
        return f"segment {self.segment}: {self.regions} regions certified again; {_coverage_words(self.starts, self.goals)}; {self.path}"


def certify_move(cell: Cell, segment: int, *, progress: Callable[[int, int], None] | None = None) -> CertifyOutcome:
    """Certify the move's saved regions again (:func:`planning.regions.iris.certify_regions`, fresh
    samples) and save them; ``progress`` gets (regions done, regions).

    Raises:
        as :func:`audit_move` for a missing or stale file; OSError: it cannot be written.
    """
    regions = load_regions(segment, cell.config.model_dir, fingerprint=cell.fingerprint)
    path = regions_path(segment, cell.config.model_dir)
    regions = certify_regions(cell, segment, regions, seed=10_000, progress=progress)
    save_regions(regions, path, fingerprint=cell.fingerprint)
    return CertifyOutcome(int(segment), len(regions), *frozen_set_coverage(cell, segment, regions), path)


@dataclass(frozen=True)
class GrowthOutcome:
    """:func:`grow_move`'s result: the growth (None when the move's regions were complete
    already), the test set's share inside its regions, and the file."""

    segment: int
    growth: RegionSet | None
    starts: float
    goals: float
    path: Path

    def line(self) -> str:
        g = self.growth
        if g is None:
            return f"segment {self.segment}: its regions are complete ({self.path}); --restart grows them afresh"
        state = "complete" if g.complete else f"stopped at seed {g.next_seed}/{g.seeds}: run again to go on"
        return (
            f"segment {self.segment}: {len(g.regions)} regions in {g.seconds:.0f} s ({g.skipped_seeds} seeds already covered, "
            f"in collision or not certified), {state}; {_coverage_words(self.starts, self.goals)}; {self.path}"
        )


@dataclass(frozen=True)
class GrowthSettings:
    """How :func:`grow_move` grows (``cell-regions``' options): ``restart`` afresh even where a
    growth is complete or under way; ``domain_radius`` (rad) bounds each region about its seed
    (None: the joint limits, or a resumed growth's own); ``max_regions`` and ``time_budget``
    (s) stop it early (a later call goes on); ``workers`` seeds at once on a local Ray, or the
    cluster at ``address``."""

    restart: bool = False
    domain_radius: float | None = None
    max_regions: int | None = None
    time_budget: float | None = None
    workers: int = 1
    address: str | None = None


def grow_move(
    cell: Cell,
    segment: int,
    settings: GrowthSettings,
    *,
    notice: Callable[[str], None] = print,
    progress: Callable[[int, int], None] | None = None,
    on_round: Callable[[int, int], None] | None = None,
) -> GrowthOutcome:
    """Grow the move's regions (:func:`planning.regions.growth.grow_regions`), each certified
    region saved as it comes: a growth under way is resumed (``notice`` says so), a complete one
    is left alone unless ``settings.restart``. Ctrl-C (KeyboardInterrupt) leaves what was saved,
    from which the same call goes on.

    Raises:
        GrowthRefused: ``settings.domain_radius`` differs from the growth under way's.
        planning.cell.fingerprint.StaleArtifactError, OSError: as :func:`planning.regions.growth.grow_regions`
            and the region file's writing.
    """
    out = regions_path(segment, cell.config.model_dir)
    resume = None if settings.restart else load_growth(segment, cell.config.model_dir, fingerprint=cell.fingerprint)
    if resume is None and not settings.restart and out.is_file() and stored_fingerprint(out) == cell.fingerprint:
        return GrowthOutcome(int(segment), None, 0.0, 0.0, out)
    radius = settings.domain_radius
    if resume is not None:
        if radius is not None and radius != resume.domain_radius:
            raise GrowthRefused(
                f"segment {int(segment)}'s growth under way bounds its regions to {domain_words(resume.domain_radius)}, not "
                f"+-{radius:g} rad: leave --domain-radius out to resume it, or add --restart to grow afresh."
            )
        radius = resume.domain_radius
        notice(f"segment {int(segment)}: resuming the growth at seed {resume.next_seed}/{resume.seeds} with {len(resume.regions)} regions")

    def save(state: RegionSet) -> None:
        save_regions(state.regions, out, fingerprint=cell.fingerprint, growth=state)

    found = grow_regions(
        cell,
        segment,
        progress=progress,
        max_regions=settings.max_regions,
        time_budget=settings.time_budget,
        resume=resume,
        on_region=save,
        domain_radius=radius,
        workers=settings.workers,
        address=settings.address,
        on_round=on_round,
    )
    save(found)
    starts, goals = frozen_set_coverage(cell, segment, found.regions) if found.regions else (0.0, 0.0)
    return GrowthOutcome(int(segment), found, starts, goals, out)
