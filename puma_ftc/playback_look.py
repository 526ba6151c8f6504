"""How a playback looks (:mod:`puma_ftc.playback`): its colours, its camera-facing texts (the
labels), and the colour legend, an HTML strip at the foot of the viewer's page."""

from __future__ import annotations

import uuid

import meshcat.geometry as mg
import numpy as np

GHOST_RGBA, FAULT_RGBA = [0.25, 0.8, 0.35, 0.3], [0.9, 0.08, 0.08, 1.0]
PAYLOAD_COLOR, DESIRED_COLOR, ACTUAL_COLOR = 0x9B30D0, 0x1A9A2A, 0x102A80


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


LEGEND_ENTRIES = (("arm", "arm: measured q(t)"), ("ghost", "desired q<sub>d</sub>(t)"),
                  ("fault", "faulty actuator's link"),
                  ("payload", "payload m<sub>0</sub>(t) (steel)"),
                  ("actual", "measured tool path"), ("desired", "desired tool path"))
"""The legend's entries: (what, its words as HTML); the arm, in its own colours, has no
swatch."""


def _css_color(rgba) -> str:
    """CSS for a colour: an int 0xRRGGBB, or [r, g, b, a] in 0 ... 1."""
    if isinstance(rgba, int):
        return f"#{rgba:06x}"
    r, g, b, a = rgba
    return f"rgba({round(255 * r)}, {round(255 * g)}, {round(255 * b)}, {a:g})"


def _swatch(what: str) -> str:
    """The HTML of ``what``'s swatch: a block, a line or a ball, in the colour it is drawn."""
    box = "display: inline-block; vertical-align: middle; margin-right: 5px; "
    if what in ("actual", "desired"):
        color = ACTUAL_COLOR if what == "actual" else DESIRED_COLOR
        return f'<i style="{box}width: 18px; height: 2px; background: {_css_color(color)}"></i>'
    if what == "payload":
        return (f'<i style="{box}width: 11px; height: 11px; border-radius: 50%; '
                f'background: {_css_color(PAYLOAD_COLOR)}"></i>')
    if what == "arm":
        return ""
    rgba = [*GHOST_RGBA[:3], 0.55] if what == "ghost" else FAULT_RGBA  # the ghost, on white
    return f'<i style="{box}width: 18px; height: 11px; background: {_css_color(rgba)}"></i>'


def legend_html(shown=None) -> str:
    """The colour legend: a ``div`` fixed at the foot of the page, centred, its entries
    wrapping onto more lines in a narrow window, letting the mouse through to the view;
    first in the page's body, it is drawn over the view and under meshcat's controls.
    ``shown``: the entries to list (names of :data:`LEGEND_ENTRIES`, one or several, listed
    in its order; None: all); ValueError for another name."""
    known = [what for what, _ in LEGEND_ENTRIES]
    shown = known if shown is None else [shown] if isinstance(shown, str) else list(shown)
    unknown = [what for what in shown if what not in known]
    if unknown:
        raise ValueError(f"no legend entry {unknown[0]!r} (known: {', '.join(known)})")
    entries = "".join(f'<span style="white-space: nowrap">{_swatch(what)}{words}</span>'
                      for what, words in LEGEND_ENTRIES if what in shown)
    return ('<div id="puma-ftc-legend" style="position: fixed; left: 50%; bottom: 10px; '
            "transform: translateX(-50%); width: max-content; max-width: calc(100vw - 20px); "
            "box-sizing: border-box; display: flex; flex-wrap: wrap; justify-content: center; "
            "gap: 3px 12px; padding: 5px 10px; background: rgba(255, 255, 255, 0.75); "
            'border-radius: 6px; font: 12px sans-serif; color: #111; pointer-events: none">'
            f"{entries}</div>")


def legend_of(trace) -> str:
    """:func:`legend_html` for a playback of ``trace``: without the faulty link's entry if
    no actuator is faulty at any sample (``trace.fault_active``), nor the payload's if m0
    is 0 throughout (``trace.payload``): neither is drawn then."""
    drawn = {"fault": np.any(trace.fault_active),
             "payload": np.any(np.asarray(trace.payload) > 0)}
    return legend_html(what for what, _ in LEGEND_ENTRIES if drawn.get(what, True))
