"""``report.html``: one self-contained page about one evaluated program.

The page holds the metrics table, the score's breakdown by factor (raw value, value function,
weight, and what each factor contributes), plots of the cumulative robot distance and execution
time per command, the goal-object checks, the commands that drew a message, and images of the
workstation before the first command and after the last. Plots are inline SVG (matplotlib,
without pyplot), images inline PNG; the page needs no network and no other file.
"""

from __future__ import annotations

import base64
import html
import io
from dataclasses import dataclass
from pathlib import Path
from typing import cast

from kitpipe.errors import ViewerError
from kitpipe.viewer.crcl import render_command
from kitpipe.viewer.playback import METRIC_LABELS, Playback, ViewInputs, format_metric
from kitpipe.viewer.render import encode_png, render_image
from kitpipe.viewer.scene import build_scene, stage_of
from kitpipe.viewer.scoring import Factor, Scoring

MAX_PLOT_POINTS = 5000
MAX_MESSAGES = 1000

FACTOR_LABELS = (
    ("right_stuff", "right stuff"),
    ("command_execution", "command execution"),
    ("distance", "distance"),
    ("time", "time"),
    ("useless_commands", "useless commands"),
)


@dataclass(frozen=True, slots=True)
class FactorRow:
    """How one factor entered the score."""

    key: str
    label: str
    raw: float
    additive: bool
    weight: int
    value: float  # after the value function (the raw value if there is none)
    contribution: str  # what it does to the score, in words and numbers


def factor_rows(scoring: Scoring, raw: tuple[float, ...]) -> tuple[FactorRow, ...]:
    """The score's breakdown: 100 · (Σ wᵢ vᵢ / Σ wᵢ, additive factors) · Π (multiplicative)."""
    factors: tuple[Factor, ...] = scoring.factors()
    total_weight = sum(f.weight for f in factors if f.additive and f.weight)
    rows = []
    for (key, label), factor, value in zip(FACTOR_LABELS, factors, raw, strict=True):
        valued = factor.value(value)
        if not factor.weight:
            contribution = "left out (weight 0)"
        elif factor.additive:
            share = 100.0 * factor.weight * valued / total_weight
            contribution = f"adds {share:.4f} of the additive {100.0:.0f}"
        else:
            contribution = f"multiplies the score by {valued:.6f}"
        rows.append(
            FactorRow(key, label, value, factor.additive, factor.weight, valued, contribution)
        )
    return tuple(rows)


def _value_function(factor: Factor) -> str:
    vf = factor.value_function
    if vf is None:
        return "none"
    return f"best {vf.best_value:g}, width {vf.width:g}, taper {vf.taper:g}, side {vf.taper_side}"


def _svg_plot(xs: list[int], ys: list[float], ylabel: str, color: str) -> str:
    from matplotlib.backends.backend_svg import FigureCanvasSVG
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 2.6), dpi=100)
    FigureCanvasSVG(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.step(xs, ys, where="post", color=color, linewidth=1.6)
    ax.set_xlabel("command")
    ax.set_ylabel(ylabel)
    ax.set_xlim(0, max(xs[-1], 1))
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    out = io.StringIO()
    fig.savefig(out, format="svg")
    text = out.getvalue()
    return text[text.index("<svg") :]  # inline: without the XML declaration and doctype


def _png_uri(data: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _table(head: tuple[str, ...], rows: list[tuple[str, ...]], table_id: str) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows
    )
    return f'<table id="{table_id}"><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>'


STYLE = """
body { font-family: sans-serif; margin: 2em auto; max-width: 64em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #ccc; padding: 2px 8px; text-align: left; }
td:nth-child(2) { font-family: monospace; }
img { max-width: 100%; border: 1px solid #ccc; }
.scenes { display: flex; gap: 1em; } .scenes figure { flex: 1; margin: 0; }
"""


def render_report(
    playback: Playback,
    *,
    title: str = "Kitting program evaluation",
    images: bool = True,
) -> str:
    """The report page of an evaluated program (the playback's position is not kept)."""
    evaluation = playback.evaluation
    inputs = playback.inputs
    data = evaluation.to_json()
    stage = stage_of(playback.restart())
    before = playback.step
    xs, distance, time_s = [0], [0.0], [0.0]
    messages: list[tuple[str, ...]] = []
    message_count = 0
    every = max(1, playback.count // MAX_PLOT_POINTS)  # long programs: plot every k-th command
    for n, (cmd, metrics, message) in enumerate(playback.metric_series(), start=1):
        if n % every == 0 or n == playback.count:
            xs.append(n)
            distance.append(metrics.total_robot_distance_m)
            time_s.append(metrics.total_execution_time_s)
        message_count += bool(message)
        if message and len(messages) < MAX_MESSAGES:
            text = render_command(cmd).split("\n")[0]
            messages.append((str(n), str(cmd.line), text, message))
    after = playback.jump(playback.count) if images else playback.step

    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f'<p>Score <b id="score">{evaluation.score:.6f}</b> with '
        f"{html.escape(inputs.scoring.source or 'a given')} scoring; "
        f"{playback.count} commands{_source(inputs)}.</p>",
        "<h2>Metrics</h2>",
        _table(
            ("metric", "value"),
            [(label, format_metric(key, cast(float, data[key]))) for key, label in METRIC_LABELS],
            "metrics",
        ),
        "<h2>Score by factor</h2>",
        "<p>score = 100 × (weighted mean of the additive factors' values) × "
        "(product of the multiplicative factors' values)</p>",
        _table(
            ("factor", "raw value", "kind", "weight", "value function", "value", "effect"),
            [
                (
                    r.label,
                    f"{r.raw:.6f}",
                    "additive" if r.additive else "multiplicative",
                    str(r.weight),
                    _value_function(f),
                    f"{r.value:.6f}",
                    r.contribution,
                )
                for r, f in zip(
                    factor_rows(inputs.scoring, evaluation.factors.as_tuple()),
                    inputs.scoring.factors(),
                    strict=True,
                )
            ],
            "factors",
        ),
        "<h2>Per command</h2>",
        '<figure id="plot-distance">',
        _svg_plot(xs, distance, "cumulative distance (m)", "#1f5eea"),
        "<figcaption>Cumulative robot distance after each command.</figcaption></figure>",
        '<figure id="plot-time">',
        _svg_plot(xs, time_s, "execution time (s)", "#d9480f"),
        "<figcaption>Cumulative execution time after each command.</figcaption></figure>",
    ]
    if images:
        first = encode_png(render_image(build_scene(before, stage), width=720, height=450))
        last = encode_png(render_image(build_scene(after, stage), width=720, height=450))
        parts += [
            "<h2>The workstation</h2>",
            '<div class="scenes">',
            f'<figure><img id="scene-before" alt="before" src="{_png_uri(first)}">',
            "<figcaption>Before the first command.</figcaption></figure>",
            f'<figure><img id="scene-after" alt="after" src="{_png_uri(last)}">',
            f"<figcaption>After command {after.index}.</figcaption></figure>",
            "</div>",
        ]
    parts += [
        "<h2>Goal objects</h2>",
        _table(
            ("goal object", "kind", "result", "net distance moved (m)"),
            [(c.name, c.kind, c.message, f"{c.distance_m:.4f}") for c in evaluation.checks],
            "checks",
        ),
        "<h2>Messages</h2>",
        f"<p>The first {MAX_MESSAGES} of {message_count} messages.</p>"
        if message_count > MAX_MESSAGES
        else "",
        _table(("command", "line", "text", "message"), messages, "messages")
        if messages
        else "<p>No command drew an error or warning.</p>",
        "</body></html>",
    ]
    return "\n".join(parts) + "\n"


def _source(inputs: ViewInputs) -> str:
    return f" from {html.escape(inputs.source)}" if inputs.source else ""


def write_report(
    playback: Playback, path: str | Path, *, title: str | None = None, images: bool = True
) -> None:
    """Write ``report.html`` (or any given path)."""
    text = render_report(playback, title=title or "Kitting program evaluation", images=images)
    try:
        Path(path).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ViewerError(f"cannot write the report: {exc.strerror}", path=path) from exc
