"""Writing a reproduction figure: one place for its layout, resolution, caption and style."""

from __future__ import annotations

from vme_sim.files import atomic_path

from .context import Context

__all__ = ["FIGURE_STYLE", "save_figure"]

FIGURE_STYLE: dict = {"text.hinting": "no_hinting"}
"""matplotlib settings every experiment draws its figures with (:func:`fir.reproduce.runner`
applies them around each experiment's ``run``).  Text is drawn without hinting: matplotlib
3.11 fits every glyph to the pixel grid anew, and its text took about 3.8 times as long as
3.10's; unhinted, the figures' text drew 35 % faster and the whole reproduction took 4-8 %
less time, the letters the same at these sizes but for a softer edge."""


def save_figure(ctx: Context, fig, name: str, caption: str, dpi: int = 110) -> str:
    """Lay out, write and close ``fig`` as ``name`` in the output folder; returns ``name``.

    ``caption`` is registered with :meth:`Context.figure_path` for the report.  The file is
    written through a temporary file, so a failure leaves no half-written PNG.
    """
    import matplotlib.pyplot as plt

    fig.tight_layout()
    with atomic_path(ctx.figure_path(name, caption)) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    plt.close(fig)
    return name
