"""``optplan view DIR``: ``preview.html`` of a plan or survey folder, failed ones included (``optplan.preview``): one
self-contained page that opens offline in any browser."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]

def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("view", help="write preview.html: the plan or survey in 3-D and on the map, with a time slider "
                       "along the trajectory (one offline file; failed plans show what failed and where)")
    p.add_argument("folder", metavar="DIR", help="an `optplan plan` or `optplan survey` output folder")
    p.add_argument("-o", "--out", default=None, metavar="FILE",
                   help="write the page here (default: DIR/preview.html, listed in the folder's summary.json so the "
                   "next plan replaces it); an existing file that is not an optplan preview is never replaced")
    p.set_defaults(func=_view)


def _view(args: argparse.Namespace) -> int:
    from optplan.errors import InputError
    from optplan.folder import add_outputs, folder_lock
    from optplan.preview import PREVIEW_FILE, preview_of_folder, write_preview
    from optplan.preview.page import GENERATOR

    folder = Path(args.folder)
    if not folder.is_dir():
        raise InputError("command line", "DIR", str(folder), "is not a folder: give an `optplan plan` or `optplan "
                         "survey` output folder")
    if args.out is not None:
        out = Path(args.out)
        if out.suffix.lower() not in (".html", ".htm"):
            raise InputError("command line", "--out", str(out), "must end in .html")
        if out.exists() and (out.is_dir() or GENERATOR not in out.read_text(errors="replace")[:4096]):
            raise InputError("command line", "--out", str(out), "exists and is not an optplan preview: it is not "
                             "replaced; choose another file or move it away")
        preview = preview_of_folder(folder)
        write_preview(preview, out)
    else:
        with folder_lock(folder):
            preview = preview_of_folder(folder)
            out = write_preview(preview, folder / PREVIEW_FILE)
            add_outputs(folder, (PREVIEW_FILE,))
    size = out.stat().st_size / 1e6
    print(f"wrote {out} ({size:.1f} MB): {preview.title}, {preview.status}; open it in a browser (works offline)")
    return 0
