"""A matplotlib Agg canvas that draws text from a cache of glyphs, for the frames of a render.

A frame of ``fir-rig render`` carries a score of short texts that change from field to field
(its title, every marker's name at its new place, the table of centres, the legend's counts).
Matplotlib lays out and rasterises every one afresh with FreeType: a few milliseconds a text,
most of a frame's time.  :class:`GlyphCanvas` is a :class:`FigureCanvasAgg` whose renderer
keeps, for every font and size, each character's advance and each glyph's bitmap at a quarter
pixel's offsets, and composes a text from them; a text seen once is then drawn at the cost of
copying its glyphs.

What differs from matplotlib's own drawing, and why it does not matter on a frame: a glyph is
placed to a quarter of a pixel, not to 1/64 (at most 1/8 pixel off), and kerning between two
characters is the font's kerning table, not the shaping engine's (a fraction of a pixel for a
pair such as "Te").  Text with formulas, rotated text, text not antialiased and characters that
fall back to another font are drawn by matplotlib as before.  The widths, heights and descents
that matplotlib lays out with are computed from the same glyphs, so alignment follows the
text as drawn.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["GlyphCanvas"]

_SUB = 4           # glyph offsets a pixel
_IDENTITY = np.array([[0x10000, 0], [0, 0x10000]])     # FreeType's 16.16 unit matrix


def _renderer_class():
    from matplotlib.backends.backend_agg import RendererAgg, get_hinting_flag
    from matplotlib.font_manager import fontManager, get_font
    from matplotlib.ft2font import Kerning, RenderMode

    class GlyphRenderer(RendererAgg):
        """RendererAgg drawing plain horizontal text from cached glyphs."""

        def __init__(self, width, height, dpi) -> None:
            super().__init__(width, height, dpi)
            self._faces: dict[Any, Any] = {}       # prop -> (font, size, {char: (glyph, adv)})
            self._bitmaps: dict[tuple, tuple[np.ndarray, int, int]] = {}
            self._kerns: dict[tuple, float] = {}
            self._texts: dict[tuple, tuple[np.ndarray, int, int]] = {}

        def _face(self, prop):
            key = (hash(prop), self.dpi)
            face = self._faces.get(key)
            if face is None:
                font = get_font(fontManager._find_fonts_by_props(prop))
                face = (font, prop.get_size_in_points(), {})
                self._faces[key] = face
            return face

        def _layout(self, s: str, prop):
            """The font, its size, the glyphs of ``s`` as (index, x in px, bbox in 1/64 px) and the
            pen's travel (px); None when a character is not in the font."""
            font, size, chars = self._face(prop)
            font.set_size(size, self.dpi)
            flags = get_hinting_flag()
            out, x, prev = [], 0.0, None
            for ch in s:
                got = chars.get(ch)
                if got is None:
                    idx = font.get_char_index(ord(ch))
                    if idx == 0 and not ch.isspace():
                        return None                # another font's glyph: matplotlib draws it
                    g = font.load_glyph(idx, flags)
                    got = chars[ch] = (idx, g.horiAdvance / 64.0, g.bbox)   # hinted, as matplotlib
                idx, adv, bbox = got
                if prev is not None:
                    k = self._kerns.get((font.fname, size, prev, idx))
                    if k is None:
                        k = self._kerns[(font.fname, size, prev, idx)] = \
                            font.get_kerning(prev, idx, Kerning.UNFITTED) / 64.0
                    x += k
                out.append((idx, x, bbox))
                x += adv
                prev = idx
            return font, size, out, x

        def get_text_width_height_descent(self, s, prop, ismath):
            if ismath or not s:
                return super().get_text_width_height_descent(s, prop, ismath)
            laid = self._layout(s, prop)
            if laid is None:
                return super().get_text_width_height_descent(s, prop, ismath)
            _, _, glyphs, pen = laid
            # as FreeType's text box in matplotlib: as wide as the pen's travel, as tall as the ink
            y0 = min(0, min(b[1] for _, _, b in glyphs))
            y1 = max(b[3] for _, _, b in glyphs)
            return pen, (y1 - y0) / 64.0, -y0 / 64.0

        def draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
            laid = None if (ismath or angle or not gc.get_antialiased() or not s) else \
                self._layout(s, prop)
            if laid is None:
                return super().draw_text(gc, x, y, s, prop, angle, ismath, mtext)
            font, size, glyphs, _ = laid
            up = self.height - y                    # FreeType's y is upwards
            ox, oy = round(x * _SUB) / _SUB, round(up * _SUB) / _SUB
            ix, iy = math.floor(ox), math.floor(oy)
            key = (s, font.fname, size, self.dpi, ox - ix, oy - iy)
            text = self._texts.get(key)
            if text is None:
                if len(self._texts) > 4096:
                    self._texts.clear()
                text = self._texts[key] = self._compose(font, size, glyphs, ox - ix, oy - iy)
            buf, left, top = text
            if buf.size:
                self._renderer.draw_text_image(
                    buf, ix + left, int(self.height) - (iy + top) + buf.shape[0], 0, gc)

        def _compose(self, font, size, glyphs, fx: float, fy: float):
            """One alpha bitmap of a text from its glyphs' bitmaps; its left and top (px from
            the origin, y up)."""
            flags = get_hinting_flag()
            parts = []
            for idx, gx, _ in glyphs:
                q = round((fx + gx) * _SUB) / _SUB
                gi, gf = math.floor(q), q - math.floor(q)
                key = (font.fname, size, self.dpi, idx, gf, fy)
                bm = self._bitmaps.get(key)
                if bm is None:
                    font.set_size(size, self.dpi)
                    font._set_transform(_IDENTITY, [round(0x40 * gf), round(0x40 * fy)])
                    b = font._render_glyph(idx, flags, RenderMode.NORMAL)
                    bm = self._bitmaps[key] = (np.array(b.buffer), int(b.left), int(b.top))
                    font._set_transform(_IDENTITY, [0, 0])   # the shared font as it was
                if bm[0].size:
                    parts.append((bm[0], gi + bm[1], bm[2]))
            if not parts:
                return np.zeros((0, 0), np.uint8), 0, 0
            left = min(p[1] for p in parts)
            right = max(p[1] + p[0].shape[1] for p in parts)
            top = max(p[2] for p in parts)
            bottom = min(p[2] - p[0].shape[0] for p in parts)
            out = np.zeros((top - bottom, right - left), np.uint8)
            for buf, gl, gt in parts:
                r0, c0 = top - gt, gl - left
                sub = out[r0:r0 + buf.shape[0], c0:c0 + buf.shape[1]]
                np.maximum(sub, buf, out=sub)
            return out, left, top

    return GlyphRenderer


def _canvas_class():
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer_class = _renderer_class()

    class GlyphCanvas(FigureCanvasAgg):
        """A FigureCanvasAgg whose renderer draws plain text from cached glyphs (module notes).

        Parameters
        ----------
        figure : matplotlib.figure.Figure
        """

        def get_renderer(self):
            w, h = self.get_width_height(physical=True)
            key = w, h, self.figure.dpi
            if self._lastKey != key:
                self.renderer = renderer_class(w, h, self.figure.dpi)
                self._lastKey = key
            return self.renderer

    return GlyphCanvas


def __getattr__(name: str):
    # matplotlib is imported only when a canvas is made
    if name == "GlyphCanvas":
        cls = _canvas_class()
        globals()["GlyphCanvas"] = cls
        return cls
    raise AttributeError(name)
