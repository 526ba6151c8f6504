"""How a playback looks (:mod:`puma_ftc.playback`): its colours, its camera-facing texts (the
labels) and the colour legend, a picture drawn with matplotlib."""

from __future__ import annotations

import base64
import io
import uuid

import meshcat.geometry as mg
import numpy as np

GHOST_RGBA, FAULT_RGBA = [0.25, 0.8, 0.35, 0.3], [0.9, 0.08, 0.08, 1.0]
PAYLOAD_COLOR, DESIRED_COLOR, ACTUAL_COLOR = 0x9B30D0, 0x1A9A2A, 0x102A80
LEGEND_WIDTH = 3.2  # the colour legend's width, in label sizes


class _TextSprite(mg.Object):
    """A camera-facing text: a Sprite mapped with meshcat's "_text" texture (viewer/src)."""

    def __init__(self, text: str, size: float, font_size: int = 40):
        mg.SceneElement.__init__(self)
        self.text, self.size, self.font_size = text, size, font_size

    def lower(self):
        texture, material = str(uuid.uuid4()), str(uuid.uuid4())
        return {"metadata": {"version": 4.5, "type": "Object"}, "geometries": [],
                "textures": [{"uuid": texture, "type": "_text", "text": self.text,
                              "font_size": self.font_size, "font_face": "sans-serif"}],
                "materials": [{"uuid": material, "type": "SpriteMaterial", "map": texture,
                               "transparent": True}],
                "object": {"uuid": self.uuid, "type": "Sprite", "material": material,
                           "matrix": np.diag([self.size] * 3 + [1.0]).flatten().tolist()}}


class _ImageSprite(mg.Object):
    """A camera-facing picture: a Sprite mapped with a PNG, ``width`` [m] wide, its height
    from the picture's aspect ``height_over_width``."""

    def __init__(self, png: bytes, width: float, height_over_width: float):
        mg.SceneElement.__init__(self)
        self.png, self.width, self.aspect = png, width, height_over_width

    def lower(self):
        image, texture, material = (str(uuid.uuid4()) for _ in range(3))
        url = "data:image/png;base64," + base64.b64encode(self.png).decode("ascii")
        return {"metadata": {"version": 4.5, "type": "Object"}, "geometries": [],
                "images": [{"uuid": image, "url": url}],
                "textures": [{"uuid": texture, "image": image}],
                "materials": [{"uuid": material, "type": "SpriteMaterial", "map": texture,
                               "transparent": True}],
                "object": {"uuid": self.uuid, "type": "Sprite", "material": material,
                           "matrix": np.diag([self.width, self.width * self.aspect, 1.0, 1.0])
                           .flatten().tolist()}}


COLOUR_LEGEND = (("arm", "arm: measured q(t)"), ("ghost", "desired $q_d(t)$"),
          ("fault", "link of a faulty actuator"), ("payload", "payload $m_0(t)$, steel"),
          ("actual", "tool path, measured"), ("desired", "tool path, desired"))
"""The legend's entries (what, the words beside its swatch), in columns of two; the arm,
drawn in its own colours, has no swatch."""


def _legend_png() -> tuple[bytes, float]:
    """The colour legend, a strip on a translucent white ground, as a PNG; and its
    height / width."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, FancyBboxPatch, Rectangle

    width, height = 6.0, 0.56  # inches, as the axes' units
    fig = Figure(figsize=(width, height), dpi=150)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1), xlim=(0, width), ylim=(0, height))
    ax.set_axis_off()
    ax.add_patch(FancyBboxPatch((0.04, 0.04), width - 0.08, height - 0.08, color="white",
                                alpha=0.75, boxstyle="round,pad=0,rounding_size=0.08"))
    hex_colour = "#{:06x}".format
    for k, (what, words) in enumerate(COLOUR_LEGEND):
        x, y = (0.15, 1.95, 4.05)[k // 2], height - 0.17 - 0.22 * (k % 2)
        if what in ("desired", "actual"):
            colour = DESIRED_COLOR if what == "desired" else ACTUAL_COLOR
            ax.add_line(Line2D([x, x + 0.22], [y, y], color=hex_colour(colour), lw=2))
        elif what == "payload":
            ax.add_patch(Circle((x + 0.11, y), 0.07, color=hex_colour(PAYLOAD_COLOR)))
        elif what != "arm":
            rgba = (*GHOST_RGBA[:3], 0.55) if what == "ghost" else FAULT_RGBA
            ax.add_patch(Rectangle((x, y - 0.07), 0.22, 0.14, color=rgba))
        ax.text(x + (0.0 if what == "arm" else 0.3), y, words, va="center", fontsize=10)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", transparent=True, metadata={"Software": None})
    return buffer.getvalue(), height / width
