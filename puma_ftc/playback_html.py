"""The self-contained HTML page of a run (:func:`export_html`): meshcat's static page,
its commands reordered (:func:`_animation_last`, the trap :mod:`puma_ftc.playback`
describes) and each large array they repeat stored once (:func:`_script`), played at its
speed (:func:`puma_ftc.meshcat_server.with_time_scale`), titled with the run, with the
colour legend, checked to fetch nothing (:func:`external_urls`)."""

from __future__ import annotations

import base64
import json
import re
from collections import Counter
from pathlib import Path

from ._files import write_text_atomically
from .meshcat_server import VIEWER as _VIEWER
from .meshcat_server import MeshcatServer, overlaid, with_time_scale
from .playback import _build_scene, _load_clip, _prepare
from .playback_look import legend_of


def export_html(trace, path, robot=None, fps: float = 30.0, speed: float = 1.0) -> Path:
    """Write the run as ONE self-contained HTML file (no server, no network); return its path.

    ``trace``: the run. ``path``: the file to write (atomically: a failure leaves any old
    file intact). ``robot``: as in :func:`play`. ``fps``: animation frames per second of
    the page's clock (at most :data:`MAX_FRAMES` + 1 of them, and as many more at most
    where a fault starts or stops between two). ``speed``: trace seconds per
    second of the page's clock, as in :func:`play` (the clip's time is the run's). The page
    plays once on opening.
    The page's title names the scenario and the controller; a strip at its foot says what
    each colour of the run shows (:func:`puma_ftc.playback_look.legend_of`). ValueError,
    before anything runs, for a ``path`` that does not end in .html or .htm (it would
    replace a run's trace.npz as readily) or is a directory; RuntimeError if the page would
    refer to an external resource (:func:`external_urls`).
    """
    check_html_path(path)
    robot, samples, fps, speed = _prepare(trace, robot, fps, speed)
    with MeshcatServer(port=0) as server:
        vis, geoms = _build_scene(server, robot, samples)
        _load_clip(vis, robot, geoms, samples, fps, play=True, speed=speed)
        html = with_time_scale(_animation_last(vis.static_html()))
        html = overlaid(_titled(html, trace), legend_of(trace))
    if external_urls(html):
        raise RuntimeError(f"the page refers to external resources: {external_urls(html)[:5]}")
    return write_text_atomically(path, html)


def check_html_path(path, what: str = "path") -> None:
    """ValueError naming ``what`` (the argument or flag) unless ``path`` names an .html or
    .htm file that is not a directory."""
    name = str(path)
    if not name.strip():
        raise ValueError(f"{what} names no file: give an .html file")
    if Path(name).is_dir():
        raise ValueError(f"{what} {name}: exists and is a directory")
    if Path(name).suffix.lower() not in (".html", ".htm"):  # not trace.npz, ...
        raise ValueError(f"{what} {name}: name an .html file (it is written whole, over what "
                         "is there)")


def _titled(html: str, trace) -> str:
    """meshcat's page with the run's scenario and controller as its title, not MeshCat."""
    import html as markup

    what = " | ".join(str(trace.meta[k]) for k in ("scenario", "controller") if k in trace.meta)
    title = markup.escape(f"{what} (puma-ftc)" if what else "puma-ftc playback")
    return html.replace("<title>MeshCat</title>", f"<title>{title}</title>", 1)


_COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)'
                      r'\s*\.then\(res => res\.arrayBuffer\(\)\)'
                      r'\s*\.then\(buffer => viewer\.handle_command_bytearray\('
                      r'new Uint8Array\(buffer\)\)\);')
_SET_ANIMATION = b"\x84\xa4type\xadset_animation"  # msgpack: {"type": "set_animation", …}


def _animation_last(html: str) -> str:
    """meshcat's page, its drawing commands run in their order and ``set_animation`` last,
    each large payload repeated across them stored once (:func:`_script`).

    meshcat's page runs each command when its ``fetch`` of a data: URL resolves, in the order
    of the scene tree, root first: ``set_animation`` (stored at the root) starts the clip,
    then the scene's nodes and their t = 0 state arrive, while the clip plays (nor is the
    order of resolution sure). Here all are read at once, then run in order, the animation
    once the scene is built.
    RuntimeError if the page is not laid out as meshcat 0.3.2 writes it.
    """
    start = html.find(_VIEWER)
    end = html.find("</script>", max(start, 0))
    blobs = _COMMAND.findall(html, start, end) if start >= 0 else []
    last = [k for k, b in enumerate(blobs) if base64.b64decode(b[:32]).startswith(_SET_ANIMATION)]
    if (start < 0 or len(last) != 1
            or _COMMAND.sub("", html[start + len(_VIEWER):end]).strip()):
        raise RuntimeError("meshcat's static page is not laid out as expected (meshcat 0.3.2): "
                           "cannot order its commands")
    blobs.append(blobs.pop(last[0]))
    return html[:start] + _script([base64.b64decode(b) for b in blobs]) + html[end:]


SHARED = 1024
"""Bytes from which a payload (an array, a string) repeated in the page is stored once."""


def _script(commands: list[bytes]) -> str:
    """The page's script: run ``commands`` (msgpack bytes) in order, each rebuilt from pieces.

    The robot, the ghost and the fault copy each send the same mesh arrays (a 2 s UR5 page:
    5.1 MB of arrays, 1.6 MB of them distinct). Each msgpack payload of at least
    :data:`SHARED` bytes that occurs more than once becomes a piece of its own, stored once;
    a command is the concatenation of its pieces, so the viewer gets the very bytes meshcat
    wrote (whatever the parse, equal pieces hold equal bytes).
    """
    spans = [_payloads(c) for c in commands]
    seen = Counter(c[a:b] for c, found in zip(commands, spans) for a, b in found)
    pieces, order = {}, []
    for command, found in zip(commands, spans):
        cuts, at = [], 0
        for a, b in found:
            if seen[command[a:b]] > 1:
                cuts += [command[at:a], command[a:b]]
                at = b
        cuts.append(command[at:])
        order.append([pieces.setdefault(p, len(pieces)) for p in cuts if p])
    fetches = ",\n".join(f'fetch("data:application/octet-binary;base64,'
                         f'{base64.b64encode(p).decode()}")' for p in pieces)
    # All read at once (one after the other is seconds slower), then run in order, each
    # command in a buffer of its own as meshcat's page gives it.
    return (f"{_VIEWER}\n(async () => {{ const pieces = [\n{fetches}\n]"
            ".map(fetched => fetched.then(res => res.arrayBuffer()));\n"
            f"for (const parts of {json.dumps(order, separators=(',', ':'))}) {{\n"
            "    try {\n"
            "        const buffers = await Promise.all(parts.map(k => pieces[k]));\n"
            "        const bytes = new Uint8Array(buffers.reduce((n, b) => n + b.byteLength, 0));\n"
            "        buffers.reduce((at, b) => (bytes.set(new Uint8Array(b), at),\n"
            "                                   at + b.byteLength), 0);\n"
            "        viewer.handle_command_bytearray(bytes);\n"
            "    } catch (e) { console.error(e); }\n} })();\n")


def _payloads(data: bytes) -> list[tuple[int, int]]:
    """(start, end) of each str, bin and ext payload of at least :data:`SHARED` bytes in the
    msgpack value ``data``, in order; [] for bytes that are not one msgpack value."""
    found = []

    def skip(at: int) -> int:  # the offset after the value at ``at``
        b = data[at]
        if b <= 0x7F or b >= 0xE0 or b in (0xC0, 0xC2, 0xC3):
            return at + 1
        if 0x80 <= b <= 0x9F or b in (0xDC, 0xDD, 0xDE, 0xDF):  # map, array
            if b <= 0x9F:
                count, at = b & 0x0F, at + 1
            else:
                width = 2 if b in (0xDC, 0xDE) else 4
                count, at = int.from_bytes(data[at + 1:at + 1 + width], "big"), at + 1 + width
            for _ in range(count * (2 if b <= 0x8F or b >= 0xDE else 1)):
                at = skip(at)
            return at
        if b in _FIXED:
            return at + 1 + _FIXED[b]
        if 0xA0 <= b <= 0xBF:
            start, size = at + 1, b & 0x1F
        elif b in _SIZED:  # str, bin, ext: a length, for ext a type byte, then the payload
            width, extra = _SIZED[b]
            size = int.from_bytes(data[at + 1:at + 1 + width], "big")
            start = at + 1 + width + extra
        else:
            raise ValueError(f"not msgpack: byte {b:#x} at {at}")
        if size >= SHARED:
            found.append((start, start + size))
        return start + size

    try:
        end = skip(0)
    except (ValueError, IndexError, RecursionError):
        return []
    return found if end == len(data) else []


_FIXED = {0xCA: 4, 0xCB: 8, 0xCC: 1, 0xCD: 2, 0xCE: 4, 0xCF: 8, 0xD0: 1, 0xD1: 2, 0xD2: 4,
          0xD3: 8, 0xD4: 2, 0xD5: 3, 0xD6: 5, 0xD7: 9, 0xD8: 17}  # numbers, fixext: bytes after
_SIZED = {0xC4: (1, 0), 0xC5: (2, 0), 0xC6: (4, 0), 0xC7: (1, 1), 0xC8: (2, 1), 0xC9: (4, 1),
          0xD9: (1, 0), 0xDA: (2, 0), 0xDB: (4, 0)}  # (length bytes, type bytes) before


_URL = re.compile(r"""\b(?:https?|wss?|ftp)://[^\s"'`<>)\\]*""", re.I)
_LINK = re.compile(r"""(?i:\b(?:src|href))\s*=\s*["'](?!data:|#)[^"']*|\burl\((?!data:)[^)]*""")
# Never fetched: XML namespace names; the websocket of Viewer.connect(), never called offline.
_NOT_FETCHED = ("http://www.w3.org/", "ws://${location.host}")


def external_urls(html: str) -> list[str]:
    """The URLs and non-``data:`` src/href/url() references in ``html`` (but _NOT_FETCHED)."""
    return [u for u in _URL.findall(html) + _LINK.findall(html) if not u.startswith(_NOT_FETCHED)]
