"""Checks report.html as headless Chromium laid it out (tests/report_html/run.sh).

argv: the report.html file, the DOM Chromium dumped after loading it, its screenshot (PNG).
The page's inline script writes, for every figure image, its natural size and laid-out box into
<pre id="figure-check"> once the page has loaded. Fails (exit 1) if the check did not run, a
figure is missing, unloaded or zero-sized, a figure of the source is not in the check, the page
refers to anything over the network, or the screenshot is not a PNG of the window's size.
"""

import json
import struct
import sys
from html.parser import HTMLParser


class Page(HTMLParser):
    """Collects figure images, network references and the figure-check text."""

    def __init__(self):
        super().__init__()
        self.images = []
        self.remote = []
        self.in_check = False
        self.check = ""

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href", "data", "poster", "action"):
            v = (a.get(key) or "").strip().lower()
            if v.startswith(("http:", "https:", "//", "ftp:", "ws:", "wss:")):
                self.remote.append(f"<{tag} {key}={v[:60]}>")
        if tag == "img":
            self.images.append(a)
        if tag == "link":
            self.remote.append("<link> element")
        if tag == "pre" and a.get("id") == "figure-check":
            self.in_check = True

    def handle_endtag(self, tag):
        if tag == "pre":
            self.in_check = False

    def handle_data(self, data):
        if self.in_check:
            self.check += data


def parse(path):
    p = Page()
    with open(path, encoding="utf-8") as f:
        p.feed(f.read())
    return p


def main():
    source, dom, shot = sys.argv[1:4]
    errors = []
    src = parse(source)
    page = parse(dom)
    for p, what in ((src, "report.html"), (page, "the rendered DOM")):
        if p.remote:
            errors.append(f"{what} refers to the network: {p.remote}")
    if not src.images:
        errors.append("report.html has no figure")
    for img in src.images:
        if not (img.get("src") or "").startswith("data:image/"):
            errors.append(f"figure {img.get('id')} is not a data: URI")
    try:
        figures = json.loads(page.check)
    except ValueError:
        figures = None
        errors.append(f"the page's figure check did not run: {page.check[:200]!r}")
    if figures is not None:
        ids = {f["id"] for f in figures}
        for img in src.images:
            if img.get("id") not in ids:
                errors.append(f"figure {img.get('id')} missing from the rendered page")
        for f in figures:
            ok = (
                f["complete"]
                and f["natural_width"] > 0
                and f["natural_height"] > 0
                and f["width"] > 0
                and f["height"] > 0
            )
            status = "ok" if ok else "NOT DRAWN"
            print(
                f"  {f['id']}: {f['natural_width']}x{f['natural_height']} image, "
                f"drawn {f['width']:.0f}x{f['height']:.0f} px: {status}"
            )
            if not ok:
                errors.append(f"figure {f['id']} not drawn: {f}")
    with open(shot, "rb") as f:
        head = f.read(24)
    if head[:8] != b"\x89PNG\r\n\x1a\n":
        errors.append("the screenshot is not a PNG")
    else:
        w, h = struct.unpack(">II", head[16:24])
        if (w, h) != (1200, 2400):
            errors.append(f"the screenshot is {w}x{h}, expected 1200x2400")
    if errors:
        for e in errors:
            print("report_html: " + e, file=sys.stderr)
        sys.exit(1)
    print(f"report_html: {len(figures)} figures drawn, nothing from the network")


if __name__ == "__main__":
    main()
