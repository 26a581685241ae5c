"""Screenshot of a replay page written by ``voabench view`` (the README's picture).

    python scripts/screenshot_replay.py paper_replay.html docs/replay.png --time 9.6

Opens the page from disk in headless Chromium (the system's ``chromium``, through playwright),
goes to robot time ``--time``, and saves the controls, the 3-D views and the 2-D plots as a PNG
reduced to a 256-colour palette (small enough to commit).
"""

from __future__ import annotations

import argparse
import io
import shutil
import sys
from pathlib import Path

ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("page", type=Path, help="HTML file written by voabench view")
    parser.add_argument("png", type=Path, help="PNG to write")
    parser.add_argument("--time", type=float, default=0.0, help="robot time to show [s]")
    parser.add_argument("--width", type=int, default=1500, help="browser width [px]")
    parser.add_argument("--height", type=int, default=1000, help="browser height [px]")
    parser.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    args = parser.parse_args(argv)
    from PIL import Image
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=args.chromium, args=ARGS)
        page = browser.new_page(viewport={"width": args.width, "height": args.height})
        page.goto(args.page.resolve().as_uri() + f"#t={args.time:g}")
        page.wait_for_function(
            "window.voabenchView && window.voabenchView.rendered >= 0 && "
            "window.voabenchView.rendered === window.voabenchView.index",
            timeout=120_000,
        )
        png = page.locator("#voabench-replay").screenshot()
        browser.close()
    image = Image.open(io.BytesIO(png)).convert("RGB").quantize(colors=256)
    args.png.parent.mkdir(parents=True, exist_ok=True)
    image.save(args.png, optimize=True)
    print(f"wrote {args.png} ({args.png.stat().st_size / 1e3:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
