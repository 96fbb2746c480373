"""The report's figures as jobs: each a call that draws and saves one figure of
:mod:`pneuhaptic.report.figures`, listed before any is drawn, so that they can be drawn
here one after the other (:func:`draw_jobs`) or in worker processes (the reproduction
report draws them in its process pool)."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from functools import partial
from pathlib import Path

from ..models.workspace import Workspace
from ..workflows.evaluate import CaseResult, time_response_runs
from .figures import time_response_figure, tracking_grid_figure
from .sections import describe_runs

_FigureJob = tuple[str, Callable[[], Path], str]
"""A figure not drawn yet: (key, a call that draws and saves it and returns its path, caption)."""


def draw_jobs(jobs: Iterable[_FigureJob]) -> dict[str, tuple[Path, str]]:
    """Draw figure jobs here, one after the other.

    Parameters
    ----------
    jobs : iterable of _FigureJob
        ``(key, draw, caption)``.

    Returns
    -------
    dict
        Key -> (path, caption), in the jobs' order.
    """
    return {key: (draw(), caption) for key, draw, caption in jobs}


def time_response_jobs(results: Sequence[CaseResult], folder: str | Path, *,
                       curves: Sequence[str] | None = None) -> list[_FigureJob]:
    """:func:`~pneuhaptic.report.figures.time_response_figures` as figure jobs, not drawn yet.

    Parameters
    ----------
    results, folder, curves
        As for :func:`~pneuhaptic.report.figures.time_response_figures`.

    Returns
    -------
    list of _FigureJob
    """
    folder = Path(folder)
    paper = {id(r): no for no, r in time_response_runs(results)}
    chosen = list(dict.fromkeys(r.curve for r in results)) if curves is None else list(curves)
    picked = {id(r): r for r in results if id(r) in paper}
    for c in chosen:
        runs = sorted((r for r in results if r.curve == c), key=lambda r: r.rate_mm_s)
        picked.update((id(r), r) for r in runs[:1] + runs[-1:])
    order = {c: k for k, c in enumerate(dict.fromkeys(r.curve for r in results))}
    jobs: list[_FigureJob] = []
    for r in sorted(picked.values(), key=lambda r: (order[r.curve], r.rate_mm_s)):
        slug = f"{r.curve.lower()}_{r.rate_mm_s:g}mms"
        if id(r) in paper:
            no = paper[id(r)]
            jobs.append((str(no), partial(time_response_figure, r, folder / f"fig{no}_{slug}.png",
                                          title=f"Fig. {no}: {r.curve} at {r.rate_mm_s:g} mm/s"),
                         f"Fig. {no}: " + _time_caption(r)))
        else:
            safe = "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in slug)
            jobs.append((f"{r.curve} at {r.rate_mm_s:g} mm/s",
                         partial(time_response_figure, r, folder / f"time_{safe}.png",
                                 title=f"{r.curve} at {r.rate_mm_s:g} mm/s", svg=False),
                         "Time response: " + _time_caption(r)))
    return jobs


def evaluation_jobs(workspace: Workspace, results: Sequence[CaseResult], folder: str | Path, *,
                    time_curves: Sequence[str] | None = None) -> list[_FigureJob]:
    """:func:`~pneuhaptic.report.figures.evaluation_figures` as figure jobs, not drawn yet.

    Parameters
    ----------
    workspace, results, folder, time_curves
        As for :func:`~pneuhaptic.report.figures.evaluation_figures`.

    Returns
    -------
    list of _FigureJob
    """
    folder = Path(folder)
    what = describe_runs(results)
    caption = (f"Fig. 12: {what}; each panel gives the mean |F - F_des| inside the workspace. "
               "Green: workspace of the identified force model; black: desired force; "
               "orange: measured force.")
    jobs: list[_FigureJob] = [("12", partial(tracking_grid_figure, workspace, results,
                                            folder / "fig12_tracking.png"), caption)]
    if len({r.rate_mm_s for r in results}) > 2:  # wider than two columns: a phone layout too
        jobs.append(("12-narrow", partial(tracking_grid_figure, workspace, results,
                                          folder / "fig12_tracking_narrow.png", columns=2),
                     caption))
    return jobs + time_response_jobs(results, folder, curves=time_curves)


def _time_caption(r: CaseResult) -> str:
    return (f"desired flow, desired and measured force against time for {r.curve} at "
            f"{r.rate_mm_s:g} mm/s (mean |F - F_des| inside the workspace {r.mean_n:.1f} N).")


# _FigureJob is private: autosummary cannot document a type alias
__all__ = ["draw_jobs", "evaluation_jobs", "time_response_jobs"]
