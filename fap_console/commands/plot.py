"""`fap-console plot FILE`: per servo, commanded, echoed and read-back values over time, with
the control bands shaded and the errors marked; a PNG or SVG (matplotlib), or text."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from ..capture.records import shown
from ..config import ConsoleConfig
from ..replay.series import PlotData, plot_data
from ..replay.source import CaptureSource, NotACapture
from ..replay.textplot import text_plot
from .common import CommandFailed, Output, UsageError
from .outputs import prepare

INSTALL = "plot needs matplotlib: pip install 'fap-console[plot]' (or --terminal for a text plot)"
FORMATS = (".png", ".svg")
BAND_COLOURS = {"AUTOPILOT": "#2ca02c", "SAFETY PILOT": "#ff7f0e", "UNKNOWN": "#9e9e9e"}
SIZE = (10.0, 2.2)
"""Inches per servo row (width, height); 100 dpi."""


def title(data: PlotData) -> str:
    when = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(data.start))
    return f"{shown(data.port or '?', 60)}  {when}  ({data.seconds:.1f} s)"


def broken(
    points: list[tuple[float, int]], gaps: list[tuple[float, float]]
) -> tuple[list[float], list[float]]:
    """The points as x and y, with a break (NaN) wherever the link was down between two."""
    t: list[float] = []
    v: list[float] = []
    g = 0
    for when, value in points:
        while g < len(gaps) and gaps[g][1] <= when:
            if t and t[-1] <= gaps[g][0]:
                t.append(gaps[g][0])
                v.append(float("nan"))
            g += 1
        t.append(when)
        v.append(float(value))
    return t, v


def skipped(data: PlotData) -> str | None:
    """What the plot left out of the file, in one line (None when nothing)."""
    parts = []
    if data.bad:
        n = sum(data.bad.values())
        why = "; ".join(f"{k} x{c}" for k, c in data.bad.most_common(3))
        parts.append(f"skipped {n} bad line{'s' if n != 1 else ''} ({why})")
    if data.backs:
        parts.append(
            f"time goes backwards {data.backs}x, first at line {data.first_back} "
            "(drawn at the time before it)"
        )
    return "; ".join(parts) if parts else None


def default_output(path: Path) -> Path:
    return Path(path.stem + ".png")  # here, not beside the capture in the state directory


def rectangles(spans: list[tuple[float, float]]) -> Any:
    """Each (start, end) as the corners of a rectangle the axes' height (numpy, as
    broken_barh makes them)."""
    import numpy as np

    x = np.array(spans, dtype=float).reshape(-1, 2)
    corners = np.zeros((len(x), 4, 2))
    corners[:, :2, 0] = x[:, :1]
    corners[:, 2:, 0] = x[:, 1:]
    corners[:, 1:3, 1] = 1.0
    return corners


def draw(data: PlotData, servos: list[int], output: Path) -> None:
    """Write the figure to `output` (.png or .svg); CommandFailed if matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.collections import PathCollection, PolyCollection
    except ImportError:
        raise CommandFailed(INSTALL) from None
    height = SIZE[1] * len(servos) + 1.0
    fig, axes = plt.subplots(len(servos), 1, sharex=True, squeeze=False, figsize=(SIZE[0], height))
    # Each control's bands as one collection of rectangles (an hour holds thousands of
    # changes: a patch each took a minute to draw), in the order each control first comes.
    spans: dict[str, list[tuple[float, float]]] = {}
    for band in data.bands:
        spans.setdefault(band.control.value, []).append((band.start, band.end))
    shapes = {name: rectangles(xs) for name, xs in spans.items()}
    paths: dict[str, Any] = {}
    """Each control's rectangles made into paths once, for the first row; the others draw
    the same paths (a path each: an hour's 10,638 bands made 42,552 of them)."""
    errors = [t for t, _ in data.errors]
    for ax, number in zip(axes[:, 0], servos, strict=True):
        s = data.servos[number - 1]
        across = ax.get_xaxis_transform()  # x in data, y the axes' height (as axvspan)
        for name, shape in shapes.items():
            style = {"transform": across, "color": BAND_COLOURS[name], "alpha": 0.15, "lw": 0}
            if name in paths:
                bands: Any = PathCollection(paths[name], label=name, **style)
            else:
                bands = PolyCollection(shape, label=name, **style)
                paths[name] = bands.get_paths()
            # Out of the data limits and the layout: the axes' limits are set below, and
            # the bands never reach past the axes (their extents over thousands of paths
            # were a tenth of the drawing's time, twice).
            bands.set_in_layout(False)
            ax.add_collection(bands, autolim=False)
        if errors:
            ax.vlines(errors, 0, 1, transform=across, color="#d62728", lw=0.8, alpha=0.7)
        if s.commanded.count:
            commanded = s.commanded.points()
            ax.step(
                [p[0] for p in commanded], [p[1] for p in commanded], where="post", lw=1.6,
                label="commanded (sent)",
            )  # fmt: skip
        if s.echoed.count:
            echoed = s.echoed.points()
            ax.plot([p[0] for p in echoed], [p[1] for p in echoed], "o", ms=3, label="echoed")
        if s.readback.count:
            xs, ys = broken(s.readback.points(), data.gaps)
            ax.plot(xs, ys, "-", lw=1, alpha=0.8, label="read-back")
        ax.set_xlim(0, max(data.seconds, 1e-3))
        ax.set_ylim(-8, 263)
        ax.set_yticks([0, 64, 128, 192, 255])
        ax.set_ylabel(f"servo {number}\n{s.name}")
        ax.grid(True, alpha=0.3)
    if data.errors:
        axes[0, 0].axvline(data.errors[0][0], color="#d62728", lw=0.8, alpha=0.7, label="error")
    axes[-1, 0].set_xlabel("seconds from start")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    top = 1 - 0.75 / height  # room for the title and the legend, in inches
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, bbox_to_anchor=(0.5, top))
    fig.suptitle(title(data), fontsize=10, y=1 - 0.1 / height)
    fig.tight_layout(rect=(0, 0, 1, top))
    # Laid out once: with no layout engine left, savefig draws the figure once, not a
    # second time first for a layout that has been done.
    fig.set_layout_engine(None)
    try:
        fig.savefig(output, dpi=100)
    except OSError as e:
        raise CommandFailed(f"cannot write {output}: {e.strerror or e}") from None
    finally:
        plt.close(fig)


def run(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    path = Path(args.file)
    output = Path(args.output) if args.output else None
    if output is not None and output.suffix.lower() not in FORMATS:
        raise UsageError(f"cannot write {output}: give a .png or .svg file name")
    try:
        source = CaptureSource.open(path)
    except NotACapture as e:
        raise CommandFailed(str(e)) from None
    if source.first is None:
        raise CommandFailed(f"{path} holds no records: nothing to plot")
    data = plot_data(source, config)
    flaws = skipped(data)
    if flaws is not None:
        out.note(f"plot: {path}: {flaws}")
    servos = sorted(set(args.servo)) if args.servo else [1, 2, 3, 4]
    if args.terminal:
        out.line(text_plot(data, servos, title(data)))
        out.result({"command": "plot", "ok": True, "terminal": True})
        return 0
    target = prepare(output or default_output(path), "the plot")  # the rule in outputs.py
    draw(data, servos, target)
    out.note(f"plot: {target}")
    out.result({"command": "plot", "output": str(target), "ok": True})
    return 0
