"""The self-contained HTML page of a run (:func:`export_html`): meshcat's static page,
its commands reordered (:func:`_animation_last`, the trap :mod:`puma_ftc.playback`
describes), titled with the run, checked to fetch nothing (:func:`external_urls`)."""

from __future__ import annotations

import base64
import re
from pathlib import Path

from ._files import write_text_atomically
from .meshcat_server import MeshcatServer
from .playback import _build_scene, _load_clip, _prepare


def export_html(trace, path, robot=None, fps: float = 30.0, speed: float = 1.0) -> Path:
    """Write the run as ONE self-contained HTML file (no server, no network); return its path.

    ``trace``: the run. ``path``: the file to write (atomically: a failure leaves any old
    file intact). ``robot``: as in :func:`play`. ``fps``: animation frames per second of
    the page's clock (at most :data:`MAX_FRAMES` + 1 in all). ``speed``: trace seconds per
    second of the page's clock, as in :func:`play`. The page plays once on opening.
    The page's title names the scenario and the controller. ValueError, before anything
    runs, for a ``path`` that does not end in .html or .htm (it would replace a run's
    trace.npz as readily) or is a directory; RuntimeError if the page would refer to an
    external resource (:func:`external_urls`).
    """
    check_html_path(path)
    robot, samples, fps, speed = _prepare(trace, robot, fps, speed)
    with MeshcatServer(port=0) as server:
        vis, geoms = _build_scene(server, robot, samples)
        _load_clip(vis, robot, geoms, samples, fps, play=True, speed=speed)
        html = _titled(_animation_last(vis.static_html()), trace)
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


_VIEWER = 'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));'
_COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)'
                      r'\s*\.then\(res => res\.arrayBuffer\(\)\)'
                      r'\s*\.then\(buffer => viewer\.handle_command_bytearray\('
                      r'new Uint8Array\(buffer\)\)\);')
_SET_ANIMATION = b"\x84\xa4type\xadset_animation"  # msgpack: {"type": "set_animation", …}


def _animation_last(html: str) -> str:
    """meshcat's page, its drawing commands run in their order and ``set_animation`` last.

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
    fetches = ",\n".join(f'fetch("data:application/octet-binary;base64,{b}")' for b in blobs)
    # All read at once (one after the other is seconds slower), then run in order.
    script = (f"{_VIEWER}\n(async () => {{ for (const buffer of [\n{fetches}\n]"
              ".map(fetched => fetched.then(res => res.arrayBuffer()))) {\n"
              "    try { viewer.handle_command_bytearray(new Uint8Array(await buffer)); }\n"
              "    catch (e) { console.error(e); }\n} })();\n")
    return html[:start] + script + html[end:]


_URL = re.compile(r"""\b(?:https?|wss?|ftp)://[^\s"'`<>)\\]*""", re.I)
_LINK = re.compile(r"""(?i:\b(?:src|href))\s*=\s*["'](?!data:|#)[^"']*|\burl\((?!data:)[^)]*""")
# Never fetched: XML namespace names; the websocket of Viewer.connect(), never called offline.
_NOT_FETCHED = ("http://www.w3.org/", "ws://${location.host}")


def external_urls(html: str) -> list[str]:
    """The URLs and non-``data:`` src/href/url() references in ``html`` (but _NOT_FETCHED)."""
    return [u for u in _URL.findall(html) + _LINK.findall(html) if not u.startswith(_NOT_FETCHED)]
