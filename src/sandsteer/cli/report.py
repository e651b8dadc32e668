"""``sandsteer report``: the tables and figures of compare, optimize, select, simulate, evaluate
and calibrate folders as one HTML page (:func:`sandsteer.report.page.build_report`)."""

from pathlib import Path



def add_parsers(sub):
    """The report command; returns its table entry (it draws)."""
    report = sub.add_parser("report", allow_abbrev=False,
                            help="tables and figures of compare/optimize/simulate/evaluate folders as an HTML page")
    report.add_argument("dirs", nargs="+", metavar="DIR", help="folders written by compare, optimize, select, "
                        "simulate, evaluate or calibrate (any mix)")
    report.add_argument("--out", required=True, metavar="DIR", help="report folder (index.html, tables/, figures/)")
    return {"report": cmd_report}


def cmd_report(args):
    from ..report.sources import check_folders

    check_folders(args.dirs)  # before the figures' libraries are imported
    from ..report.page import build_report

    record = build_report(args.dirs, args.out)
    for note in record["notes"]:
        print(f"note          {note}")
    print(f"written       {Path(args.out)}/ (index.html, {len(record['tables'])} tables in tables/ as CSV and Markdown, "
          f"{len(record['figures'])} figures in figures/ as PNG and SVG, report.json)")
    return 0
