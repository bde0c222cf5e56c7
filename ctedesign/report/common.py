"""What every figure and table of the report shares: axis label, legend and limit lines, PNG bytes,
the number cells."""

import io
import math

#: x-axis label of every plot against the hub rotation (positive counter-clockwise, as every angle of the product)
HUB_ROTATION_LABEL = "hub rotation [deg] (+: counter-clockwise, -: clockwise)"


def outside_legend(ax, **options):
    """Legend to the right of the axes, off the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8, **options)


def limit_line(ax, value: float, text: str, vertical: bool = False, color: str = "k", left: bool = False,
               below: bool = False):
    """A dotted limit line labelled on the plot itself (at its right end, or ``left``; above it, or
    ``below``; a vertical one at its top)."""
    if vertical:
        ax.axvline(value, color=color, ls=":", lw=1.2)
        ax.annotate(text, (value, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -3),
                    textcoords="offset points", ha="left", va="top", fontsize=8, color=color)
    else:
        ax.axhline(value, color=color, ls=":", lw=1.2)
        ax.annotate(text, (0.0 if left else 1.0, value), xycoords=("axes fraction", "data"),
                    xytext=(3 if left else -3, -3 if below else 3), textcoords="offset points",
                    ha="left" if left else "right", va="top" if below else "bottom", fontsize=8, color=color)


def _fmt(value, width: int, decimals: int) -> str:
    return f"{'-':>{width}}" if value is None or not math.isfinite(value) else f"{value:{width}.{decimals}f}"


def _png(figure, dpi: int = 110) -> bytes:
    """PNG bytes of a matplotlib figure."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi)
    return buffer.getvalue()
