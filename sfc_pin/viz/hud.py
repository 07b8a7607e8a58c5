"""A view's caption, legend and clock, live as PNG panels (docs/viewer.md#the-live-view)."""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import Any

import numpy as np

from sfc_pin.viz.framing import FOV
from sfc_pin.viz.meshcat_kit import kit
from sfc_pin.viz.parts import GHOST_RGBA
from sfc_pin.viz.paths import ACTUAL_PATH_RGB, DESIRED_PATH_RGB

__all__ = ["HUD_ROOT", "LiveHud", "caption_text", "hud_image", "legend_entries"]

HUD_ROOT = "/Cameras/default/rotated/<object>/sfc_hud"  #: the live HUD's node, under the camera
_HUD_DISTANCE = 0.1  # in front of the camera [m]: the HUD plane
_HUD_PX = 2.0 * np.tan(FOV / 2.0) * _HUD_DISTANCE / 800.0  # HUD units per pixel at 800 px


def caption_text(robot: str, controller: str | None = None,
                 payload: float | str | None = None) -> str:
    """The caption of a view: robot, controller and payload [kg] (or its schedule ``T:KG,...``)."""
    parts = [str(robot)]
    if controller:
        parts.append(str(controller))
    if isinstance(payload, str):
        parts.append(f"payload schedule {payload} (s:kg)")
    elif payload is not None:
        parts.append("no payload" if float(payload) == 0.0 else f"payload {float(payload):g} kg")
    return " · ".join(parts)


def legend_entries(frame: str | None, ghost: bool) -> list[tuple[str, str, tuple[float, ...]]]:
    """The legend: (kind, text, colour) of each path and of the ghost."""
    tip = f" ({frame})" if frame else ""
    entries = [("line", f"desired tip path{tip}", DESIRED_PATH_RGB),
               ("line", f"actual tip path{tip}", ACTUAL_PATH_RGB),
               ("ghost", "ghost: desired configuration", GHOST_RGBA)]
    return entries if ghost else entries[1:2]


def hud_image(lines: Sequence[tuple[str, str, tuple[float, ...] | None]], font_size: int,
              width: int = 0) -> tuple[bytes, int, int]:
    """A PNG panel (bytes, width, height [px]) at least ``width`` px wide of lines (kind, text,
    colour), kind ``title`` or ``clock`` (bold), ``line`` or ``ghost`` (with a swatch)."""
    from PIL import Image, ImageDraw, ImageFont

    font: Any
    try:
        font = ImageFont.load_default(size=font_size)
        bold = ImageFont.load_default(size=int(font_size * 1.15))
    except TypeError:  # Pillow < 10.1: a bitmap font of one size
        font = bold = ImageFont.load_default()
    row, pad, swatch = int(font_size * 1.55), int(font_size * 0.6), int(2.6 * font_size)
    fonts = [bold if kind in ("title", "clock") else font for kind, _, _ in lines]
    measure = ImageDraw.Draw(Image.new("RGBA", (1, 1)))
    widths = [int(measure.textlength(text, font=face))
              + (swatch if kind in ("line", "ghost") else 0)
              for (kind, text, _), face in zip(lines, fonts, strict=True)]
    width = max(width, max(widths, default=0) + 2 * pad)
    width += width % 2
    image = Image.new("RGBA", (width, 2 * pad + row * len(lines)), (255, 255, 255, 215))
    draw = ImageDraw.Draw(image)
    for k, ((kind, text, colour), face) in enumerate(zip(lines, fonts, strict=True)):
        y, x = pad + k * row, pad
        if kind in ("line", "ghost") and colour is not None:
            rgb = tuple(round(255 * c) for c in colour[:3])
            if kind == "line":
                draw.rectangle([x, y + row // 2 - 3, x + 2 * font_size, y + row // 2 + 2],
                               fill=(*rgb, 255))
            else:
                draw.rectangle([x, y + 4, x + 2 * font_size, y + row - 6],
                               fill=(*rgb, 140), outline=(*rgb, 255), width=2)
            x += swatch
        draw.text((x, y + row // 2), text, font=face, fill=(25, 25, 25, 255), anchor="lm")
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    return buffer.getvalue(), image.width, image.height


class LiveHud:
    """The live view's caption, legend and clock; each node's ``text`` property holds its text."""

    def __init__(self, vis: Any, title: str,
                 legend: Sequence[tuple[str, str, tuple[float, ...] | None]]) -> None:
        self.vis = vis
        half = np.tan(FOV / 2.0) * _HUD_DISTANCE  # half the view's height, in HUD units
        png, w, h = hud_image([("title", title, None)], 17)
        self._panel("caption", png, w, h, half - (h / 2 + 10) * _HUD_PX, title)
        self._clock_y = half - (h + 10 + 22) * _HUD_PX
        png, w, h = hud_image(legend, 15)
        self._panel("legend", png, w, h, -half + (h / 2 + 10) * _HUD_PX,
                    "\n".join(text for _, text, _ in legend))
        self._clock = ""

    def _panel(self, name: str, png: bytes, width: int, height: int, y: float, text: str) -> None:
        """A plane showing ``png`` (``width`` x ``height`` [px]) at height ``y`` [m], on top."""
        mg = kit().mg
        texture = mg.ImageTexture(mg.PngImage(png), minFilter=1006, magFilter=1006)  # linear
        material = mg.MeshBasicMaterial(map=texture, transparent=True, depthTest=False,
                                        depthWrite=False)
        node = self.vis[f"{HUD_ROOT}/{name}"]
        node.set_object(kit().pinviz.Plane(width * _HUD_PX, height * _HUD_PX), material)
        node.set_transform(kit().tf.translation_matrix((0.0, y, -_HUD_DISTANCE)))
        node.set_property("text", text)

    def show_time(self, t: float) -> None:
        """Show the time ``t`` [s] on the clock (redrawn only when its text changes)."""
        if (text := f"t = {t:.2f} s") != self._clock:
            png, w, h = hud_image([("clock", text, None)], 20, width=150)
            self._panel("clock", png, w, h, self._clock_y, text)
            self._clock = text
