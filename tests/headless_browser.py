"""Render an HTML report in a headless Chromium: screenshot, DOM dump and a load check.

Test tooling (not shipped in the wheel): proves that a report opens from disk in a real
browser, loads nothing from anywhere, and draws something. pytest's ``pythonpath`` setting
(pyproject.toml) puts ``tests/`` on the path, so every test imports it as
``headless_browser``. Needs a Chromium or Chrome executable (Debian: ``apt-get install
chromium``); :func:`find_browser` returns None where there is none, so callers can skip.

Every browser run gets a fresh temporary profile (``--user-data-dir``), no network features
(``--disable-background-networking`` and friends, host names resolved to nothing), and a
timeout after which the browser's whole process group is killed.
"""

from __future__ import annotations

import contextlib
import html
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from modalid.errors import ModalidError

__all__ = [
    "BrowserError",
    "PageCheck",
    "check_page",
    "dump_dom",
    "find_browser",
    "png_size",
    "screenshot",
]

_CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable",
               "/usr/bin/chromium", "/usr/bin/chromium-browser")
_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--hide-scrollbars",
    "--host-resolver-rules=MAP * ~NOTFOUND",
)
_PROBE_ID = "modalid-load-probe"
_MAX_OVERFLOWING = 50  # elements listed by the layout check; the first ones tell the story
# Runs after the load event; reports what the page loaded (links, <a href>, are navigation,
# not loads) and which elements stick out of the window sideways outside any container
# that clips or scrolls them. Only ever injected into a temporary copy of the report (the
# report itself has no script).
_PROBE = (
    "<script>window.addEventListener('load',function(){"
    "var imgs=Array.prototype.slice.call(document.images);"
    "var broken=[];imgs.forEach(function(im,i){if(!(im.complete&&im.naturalWidth>0))"
    "{broken.push(i);}});"
    "var anchors=[];Array.prototype.forEach.call(document.querySelectorAll('a[href^=\"#\"]'),"
    "function(a){var id=decodeURIComponent(a.getAttribute('href').slice(1));"
    "if(!document.getElementById(id)){anchors.push(id);}});"
    "var res=performance.getEntriesByType('resource').map(function(e){return e.name;});"
    "Array.prototype.forEach.call(document.querySelectorAll("
    "'[src],[href],[srcset],[poster],object[data]'),function(e){"
    "['src','href','srcset','poster','data'].forEach(function(a){var v=e.getAttribute(a);"
    "if(v&&!/^(data:|#)/i.test(v.trim())&&(a!=='data'||e.tagName==='OBJECT')"
    "&&!(a==='href'&&e.tagName==='A')){"
    "res.push(e.tagName.toLowerCase()+' '+a+'='+v);}});});"
    "var css=Array.prototype.map.call(document.querySelectorAll('style,[style]'),"
    "function(e){return e.tagName==='STYLE'?e.textContent:e.getAttribute('style');}).join(' ');"
    r"(css.match(/url\(\s*(?!['\"]?\s*data:)[^)]*\)|@import[^;]*/gi)||[])"
    ".forEach(function(m){res.push('css '+m);});"
    "var ids=Array.prototype.map.call(document.querySelectorAll('[id]'),"
    "function(e){return e.id;});"
    "var vw=document.documentElement.clientWidth;var over=[];"
    "Array.prototype.forEach.call(document.body.querySelectorAll('*'),function(e){"
    "var r=e.getBoundingClientRect();if((r.width===0&&r.height===0)||"
    "(r.right<=vw+1&&r.left>=-1)){return;}"
    "for(var q=e.parentElement;q&&q!==document.body;q=q.parentElement){"
    "if(/^(auto|scroll|hidden|clip)$/.test(getComputedStyle(q).overflowX)){return;}}"
    "if(over.length<" + str(_MAX_OVERFLOWING) + "){over.push(e.tagName.toLowerCase()+"
    "(e.id?'#'+e.id:'')+(typeof e.className==='string'&&e.className?"
    "'.'+e.className.trim().split(/\\s+/).join('.'):''));}});"
    "var out=document.createElement('pre');out.id='" + _PROBE_ID + "';"
    "out.textContent=JSON.stringify({title:document.title,images:imgs.length,"
    "broken:broken,anchors:anchors,resources:res,ids:ids,overflowing:over,"
    "viewport:vw,"
    "width:document.documentElement.scrollWidth,"
    "height:document.documentElement.scrollHeight});"
    "document.body.appendChild(out);});</script>"
)


class BrowserError(ModalidError, RuntimeError):
    """The browser is missing, failed, timed out or produced no output."""


@dataclass(frozen=True, slots=True)
class PageCheck:
    """What a headless browser saw when it loaded a page.

    Parameters
    ----------
    title : str
        ``document.title``.
    ids : tuple of str
        Every element id in the page, in document order.
    n_images : int
        Number of ``<img>`` elements.
    broken_images : tuple of int
        Indices of images that did not decode (not complete, or zero natural width).
    broken_anchors : tuple of str
        Targets of in-page links (``href="#..."``) with no element of that id.
    resources : tuple of str
        Every reference the page makes to something outside itself: resources the browser
        fetched (its resource timing entries), ``src`` / ``href`` / ``srcset`` / ``poster``
        attributes that are not ``data:`` URIs or in-page anchors, and CSS ``url(...)`` /
        ``@import`` that is not a ``data:`` URI. Links (``<a href>``) are navigation, not
        loads, and are not listed. A self-contained report has none.
    console : tuple of str
        Browser console / resource-failure lines from the browser's log.
    page_size : tuple of int
        Laid-out document width and height [CSS px].
    overflowing : tuple of str
        Elements (``tag#id.class``, at most 50) whose box reaches past the window's left
        or right edge and that no ancestor clips or scrolls (``overflow-x`` auto, scroll,
        hidden or clip): what a reader of that window width would find cut off or would
        have to scroll the whole page sideways for. Not part of :attr:`ok`, which is about
        loading; a layout test checks it at the width it cares about.
    viewport_width : int
        Width of the window's layout viewport [CSS px] the check ran at.
    """

    title: str
    ids: tuple[str, ...]
    n_images: int
    broken_images: tuple[int, ...]
    broken_anchors: tuple[str, ...]
    resources: tuple[str, ...]
    console: tuple[str, ...]
    page_size: tuple[int, int]
    overflowing: tuple[str, ...] = ()
    viewport_width: int = 0

    @property
    def ok(self) -> bool:
        """No broken image, no broken anchor, nothing fetched, no console message."""
        return not (self.broken_images or self.broken_anchors or self.resources
                    or self.console)


def find_browser() -> str | None:
    """Path of a Chromium / Chrome executable, or None.

    The environment variable ``MODALID_BROWSER`` names one explicitly; otherwise
    ``chromium``, ``chromium-browser``, ``google-chrome`` are looked up on ``PATH``.
    """
    explicit = os.environ.get("MODALID_BROWSER")
    for name in ((explicit,) if explicit else ()) + _CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


def _browser(browser: str | None) -> str:
    found = browser or find_browser()
    if not found:
        raise BrowserError(
            "no Chromium / Chrome browser found (looked for " + ", ".join(_CANDIDATES[:4])
            + "; set MODALID_BROWSER or apt-get install chromium)"
        )
    return found


def _run(
    browser: str | None, args: Sequence[str], url: str, timeout: float
) -> tuple[str, str]:
    """Run the browser with a throw-away profile; (stdout, stderr). Kills its group on timeout."""
    executable = _browser(browser)
    with tempfile.TemporaryDirectory(prefix="modalid-browser-") as profile:
        command = [executable, *_FLAGS, f"--user-data-dir={profile}", *args, url]
        env = {**os.environ, "HOME": profile}
        with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              stdin=subprocess.DEVNULL, text=True, env=env,
                              start_new_session=True) as process:
            try:
                out, err = process.communicate(timeout=timeout)
            except subprocess.TimeoutExpired as expired:
                _kill_group(process.pid)
                process.communicate()
                raise BrowserError(f"{executable} did not finish within {timeout:g} s on "
                                   f"{url}") from expired
            finally:
                _kill_group(process.pid)
        if process.returncode != 0:
            tail = "\n".join(err.strip().splitlines()[-5:])
            raise BrowserError(f"{executable} exited with code {process.returncode} on {url}:"
                               f"\n{tail}")
    return out, err


def _kill_group(pid: int) -> None:
    """End the browser's own process group (helpers it left behind), if any remain."""
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pid, signal.SIGKILL)


def _url(html_path: str | os.PathLike[str]) -> str:
    path = Path(html_path).resolve()
    if not path.is_file():
        raise BrowserError(f"{path}: no such file")
    return path.as_uri()


def screenshot(
    html_path: str | os.PathLike[str],
    png_path: str | os.PathLike[str],
    *,
    window_size: tuple[int, int] = (1280, 2000),
    browser: str | None = None,
    timeout: float = 60.0,
) -> Path:
    """Render ``html_path`` headless and save a PNG screenshot of the window.

    Parameters
    ----------
    html_path : path
        The HTML file (opened as a ``file://`` URL).
    png_path : path
        Where to write the screenshot.
    window_size : (int, int)
        Window width and height [px]; the screenshot has this size.
    browser : str, optional
        Browser executable (default: :func:`find_browser`).
    timeout : float
        Seconds before the browser is killed and BrowserError raised.

    Returns
    -------
    pathlib.Path
        ``png_path``.
    """
    target = Path(png_path).resolve()
    target.unlink(missing_ok=True)
    width, height = (int(v) for v in window_size)
    _run(browser, [f"--screenshot={target}", f"--window-size={width},{height}"],
         _url(html_path), timeout)
    if not target.is_file() or target.stat().st_size == 0:
        raise BrowserError(f"the browser wrote no screenshot to {target}")
    return target


def dump_dom(
    html_path: str | os.PathLike[str],
    *,
    browser: str | None = None,
    timeout: float = 60.0,
    virtual_time_budget: int = 2000,
) -> str:
    """The document as serialised by the browser after loading ``html_path``.

    ``virtual_time_budget`` [ms of the page's virtual clock] lets load handlers run first.
    """
    out, _ = _run(browser, ["--dump-dom", f"--virtual-time-budget={int(virtual_time_budget)}"],
                  _url(html_path), timeout)
    return out


def check_page(
    html_path: str | os.PathLike[str],
    *,
    browser: str | None = None,
    timeout: float = 60.0,
    window_size: tuple[int, int] | None = None,
) -> PageCheck:
    """Load a copy of the page with a probe script and report what the browser saw.

    The report itself is not modified: a temporary copy, in the same folder (so relative
    references would resolve as they do for the original), gets a script that runs on the
    load event and writes images, anchors, fetched resources, ids and the elements that
    overflow the window sideways into the DOM, which :func:`dump_dom` then returns.

    ``window_size`` (width, height) [px] sets the window the page is laid out in (default:
    the browser's headless default, some 800 px wide).
    """
    source = Path(html_path).resolve()
    text = source.read_text(encoding="utf-8")
    closing = text.rfind("</body>")
    probed = text[:closing] + _PROBE + text[closing:] if closing >= 0 else text + _PROBE
    handle, temp = tempfile.mkstemp(prefix=f".{source.stem}.probe.", suffix=".html",
                                    dir=source.parent)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(probed)
        size = [] if window_size is None else [
            f"--window-size={int(window_size[0])},{int(window_size[1])}"]
        out, err = _run(browser, ["--dump-dom", "--virtual-time-budget=2000",
                                  "--enable-logging=stderr", "--v=0", *size], _url(temp),
                        timeout)
    finally:
        Path(temp).unlink(missing_ok=True)
    match = re.search(rf'<pre id="{_PROBE_ID}">(.*?)</pre>', out, flags=re.DOTALL)
    if match is None:
        raise BrowserError(f"{source}: the load probe did not run (page did not finish "
                           "loading)")
    found = json.loads(html.unescape(match.group(1)))
    console = tuple(line for line in err.splitlines()
                    if ":CONSOLE" in line or "Failed to load resource" in line)
    return PageCheck(
        title=str(found["title"]),
        ids=tuple(i for i in found["ids"] if i != _PROBE_ID),
        n_images=int(found["images"]),
        broken_images=tuple(int(i) for i in found["broken"]),
        broken_anchors=tuple(str(a) for a in found["anchors"]),
        resources=tuple(str(r) for r in found["resources"]),
        console=console,
        page_size=(int(found["width"]), int(found["height"])),
        overflowing=tuple(str(e) for e in found["overflowing"]),
        viewport_width=int(found["viewport"]),
    )


def png_size(path: str | os.PathLike[str]) -> tuple[int, int]:
    """Width and height [px] of a PNG file, from its IHDR header.

    Raises
    ------
    BrowserError
        If the file is not a PNG.
    """
    with open(path, "rb") as stream:
        head = stream.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise BrowserError(f"{path}: not a PNG file")
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
