"""The dashboard's plots, written as SVG text on the server (no plotting library, no script
in the page): a line plot of weights over steps and a bar chart of marginals."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from html import escape

__all__ = ["Series", "bar_chart", "line_plot"]

# Colour-blind-safe (Okabe & Ito 2008), cycled when there are more series.
PALETTE = ("#0072b2", "#e69f00", "#009e73", "#cc79a7", "#56b4e9", "#d55e00", "#f0e442", "#000")


@dataclass(frozen=True)
class Series:
    """One line: its label and a value per step (``None`` where the formula did not exist)."""

    label: str
    values: tuple[float | None, ...]


def _ticks(low: float, high: float, count: int = 5) -> list[float]:
    """Round tick values covering [low, high].

    >>> _ticks(0.0, 1.0)
    [0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
    >>> _ticks(3.0, 3.0)
    [2.0, 2.5, 3.0, 3.5, 4.0]
    """
    if high - low < 1e-12:
        low, high = low - 1, high + 1
    raw = (high - low) / count
    magnitude = 10 ** math.floor(math.log10(raw))
    step = next(m * magnitude for m in (1, 2, 2.5, 5, 10) if m * magnitude >= raw)
    first = math.floor(low / step + 1e-9)
    last = math.ceil(high / step - 1e-9)
    return [k * step for k in range(first, last + 1)]


def line_plot(
    series: Sequence[Series],
    *,
    marks: Mapping[int, str] | None = None,
    x_label: str = "step",
    y_label: str = "weight",
) -> str:
    """An SVG line plot of ``series`` (x: the index of a value, one per step), with a
    dashed vertical line and a label at each step of ``marks`` (the undo steps).

    >>> svg = line_plot([Series("a", (0.0, 1.0, None, 2.0))], marks={3: "undo to 1"})
    >>> svg.count("<polyline"), 'data-label="a"' in svg, svg.count('class="mark"')
    (2, True, 1)
    """
    width, height = 720, 360
    left, right, top, bottom = 64, 16, 16, 48
    steps = max((len(s.values) for s in series), default=1)
    finite = [v for s in series for v in s.values if v is not None and math.isfinite(v)]
    ticks = _ticks(min(finite, default=0.0), max(finite, default=1.0))
    y_low, y_high = ticks[0], ticks[-1]
    plot_w, plot_h = width - left - right, height - top - bottom

    def x(step: int) -> float:
        return left + (plot_w * step / (steps - 1) if steps > 1 else plot_w / 2)

    def y(value: float) -> float:
        return top + plot_h * (1 - (value - y_low) / (y_high - y_low))

    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" '
        f'width="{width}" height="{height}" role="img" class="plot">',
        f'<rect x="{left}" y="{top}" width="{plot_w}" height="{plot_h}" fill="none" '
        'stroke="#999"/>',
    ]
    for tick in ticks:
        parts.append(
            f'<line x1="{left}" x2="{left + plot_w}" y1="{y(tick):.1f}" y2="{y(tick):.1f}" '
            f'stroke="#eee"/><text x="{left - 6}" y="{y(tick) + 4:.1f}" text-anchor="end" '
            f'font-size="11">{tick:g}</text>'
        )
    every = max(1, math.ceil(steps / 20))  # at most ~20 step labels
    for step in range(0, steps, every):
        parts.append(
            f'<text x="{x(step):.1f}" y="{top + plot_h + 16}" text-anchor="middle" '
            f'font-size="11">{step}</text>'
        )
    parts.append(
        f'<text x="{left + plot_w / 2}" y="{height - 8}" text-anchor="middle" '
        f'font-size="12">{escape(x_label)}</text>'
        f'<text x="14" y="{top + plot_h / 2}" text-anchor="middle" font-size="12" '
        f'transform="rotate(-90 14 {top + plot_h / 2})">{escape(y_label)}</text>'
    )
    for step, label in sorted((marks or {}).items()):
        parts.append(
            f'<g class="mark"><line x1="{x(step):.1f}" x2="{x(step):.1f}" y1="{top}" '
            f'y2="{top + plot_h}" stroke="#d55e00" stroke-dasharray="4 3"/>'
            f'<text x="{x(step) - 4:.1f}" y="{top + 12}" text-anchor="end" font-size="11" '
            f'fill="#d55e00">{escape(label)}</text></g>'
        )
    for k, line in enumerate(series):
        colour = PALETTE[k % len(PALETTE)]
        # A gap where the formula did not exist (or is hard): the line is broken there.
        runs: list[list[str]] = [[]]
        for step, value in enumerate(line.values):
            if value is None or not math.isfinite(value):
                runs.append([])
            else:
                runs[-1].append(f"{x(step):.1f},{y(value):.1f}")
        label = escape(line.label)
        for run in runs:
            if run:
                parts.append(
                    f'<polyline points="{" ".join(run)}" fill="none" stroke="{colour}" '
                    f'stroke-width="2" data-label="{label}"><title>{label}</title></polyline>'
                )
                parts.extend(
                    f'<circle cx="{p.split(",")[0]}" cy="{p.split(",")[1]}" r="3" fill="{colour}"/>'
                    for p in run
                )
    parts.append("</svg>")
    return "".join(parts)


def bar_chart(values: Sequence[tuple[str, float]]) -> str:
    """A horizontal SVG bar per ``(label, probability)``, probabilities in [0, 1].

    >>> svg = bar_chart([("P(A)", 0.25)])
    >>> 'width="100.0"' in svg, "0.250" in svg
    (True, True)
    """
    label_w, bar_w, row_h = 300, 400, 20
    height = row_h * len(values) + 24
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {label_w + bar_w + 60} '
        f'{height}" width="{label_w + bar_w + 60}" height="{height}" role="img" class="bars">'
    ]
    for tick in (0.0, 0.25, 0.5, 0.75, 1.0):
        px = label_w + bar_w * tick
        parts.append(
            f'<line x1="{px}" x2="{px}" y1="0" y2="{height - 20}" stroke="#eee"/>'
            f'<text x="{px}" y="{height - 6}" text-anchor="middle" font-size="11">{tick:g}</text>'
        )
    for row, (label, probability) in enumerate(values):
        top = row * row_h
        text = escape(label)
        parts.append(
            f'<text x="{label_w - 6}" y="{top + 14}" text-anchor="end" font-size="12">{text}'
            f'</text><rect x="{label_w}" y="{top + 3}" width="{bar_w * probability:.1f}" '
            f'height="{row_h - 6}" fill="{PALETTE[0]}"><title>{text}: {probability:.4f}</title>'
            f'</rect><text x="{label_w + bar_w * probability + 4:.1f}" y="{top + 14}" '
            f'font-size="11">{probability:.3f}</text>'
        )
    parts.append("</svg>")
    return "".join(parts)
