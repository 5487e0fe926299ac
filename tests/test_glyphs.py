"""Tests of the glyph-caching canvas that draws the text of render's frames."""

import numpy as np
import pytest

TEXTS = ["malleolus (30)", "trochanter (1)", "Te AV Wa", "0", "250", "pixel", "j",
         "found: line, pixel", "gait6: 75 of 200 probes, 10.59 of 20 ms"]


def _canvases():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from fir.glyphs import GlyphCanvas
    return [cls(Figure(figsize=(4, 2), dpi=100)) for cls in (GlyphCanvas, FigureCanvasAgg)]


@pytest.mark.parametrize("family", ["sans-serif", "monospace"])
@pytest.mark.parametrize("size", [6.3, 14.0])
def test_text_boxes_are_matplotlibs(family, size):
    """Width, height and descent of a text are matplotlib's own (what alignment is done with)."""
    from matplotlib.font_manager import FontProperties
    glyph, agg = (c.get_renderer() for c in _canvases())
    prop = FontProperties(family=family, size=size)
    for s in TEXTS:
        np.testing.assert_allclose(glyph.get_text_width_height_descent(s, prop, False),
                                   agg.get_text_width_height_descent(s, prop, False), atol=0.01)


def test_drawn_text_is_matplotlibs():
    """The same texts drawn by both canvases differ only where a glyph lands a quarter pixel
    apart; a formula and rotated text are drawn by matplotlib itself."""
    images = []
    for canvas in _canvases():
        fig = canvas.figure
        for i, s in enumerate(TEXTS):
            fig.text(0.02, 0.95 - i * 0.1, s, fontsize=7, va="top", parse_math=False)
        fig.text(0.7, 0.5, r"$x^2_i$", fontsize=10)
        fig.text(0.9, 0.5, "rotated", rotation=90, fontsize=7)
        canvas.draw()
        images.append(np.asarray(canvas.buffer_rgba())[..., :3].astype(int))
    ink = (images[1] < 128).any(axis=-1)
    assert ink.sum() > 1000
    differ = np.abs(images[0] - images[1]).max(axis=-1) > 60
    assert differ.sum() < 0.02 * ink.sum()
