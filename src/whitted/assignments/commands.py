"""``whitted assignment make|grade|sandbox`` (registered by ``whitted.cli``).

Exit status: 0 when done (a low score is not an error); 2 for a mistake in
the spec, an option or a folder (one line, no traceback).
"""

from __future__ import annotations

import argparse

from whitted.errors import InputError


def register(subparsers) -> None:
    """Add ``assignment`` with its actions to the ``whitted`` command."""
    p = subparsers.add_parser(
        "assignment", help="course assignments: make a starter project, grade a submission",
        description="Assignments from a spec (TOML): the functions students write, the scenes, points and "
                    "thresholds. `make` writes a starter project and the staff's hidden tests; `grade` runs a "
                    "submission's functions in a sandbox against the reference and writes Gradescope's results.json.")
    sub = p.add_subparsers(dest="assignment_command", metavar="ACTION", required=True)

    m = sub.add_parser(
        "make", help="write a student starter project (stubs, visible tests, reference images)",
        description="Write the starter project for SPEC into DIR: the project's tracer with the named functions "
                    "replaced by stubs (signature, docstring and lecture step kept), the visible scenes, visible "
                    "unit-test data and reference images, pytest tests and a README. With --hidden-out, also the "
                    "staff's folder of all test data (visible and hidden), the spec and every scene.")
    m.add_argument("spec", metavar="SPEC", help="the assignment spec (assignment.toml, or its folder)")
    m.add_argument("-o", "--output", required=True, metavar="DIR", help="the starter project's folder (new or empty)")
    m.add_argument("--hidden-out", metavar="HDIR", help="also write the hidden tests and references here (staff only)")
    m.add_argument("--force", action="store_true", help="replace DIR / HDIR if an earlier make wrote them")
    m.set_defaults(func=run_make)

    g = sub.add_parser(
        "grade", help="grade one submission: unit tests, scene renders, results.json and a report",
        description="Grade SUBMISSION (a folder or .zip: the starter project, or just the module files) against "
                    "SPEC. Each function is unit-tested against the reference's answers on random inputs and edge "
                    "cases, and the scenes are rendered with the student's functions and diffed with the image "
                    "grader; student code runs in child processes with time, memory and output limits and, where "
                    "the machine allows, no network. Writes OUT/results.json (Gradescope), OUT/report.html (with "
                    "the diff pictures) and OUT/report.txt. Without --hidden: the visible tests only.")
    g.add_argument("submission", metavar="SUBMISSION", help="folder or .zip with the student's files")
    g.add_argument("--spec", required=True, metavar="SPEC", help="the assignment spec (assignment.toml, or its folder)")
    g.add_argument("-o", "--output", default="grade", metavar="OUT", help="output folder (default: grade)")
    g.add_argument("--hidden", metavar="DIR", help="the staff's hidden folder from `make --hidden-out`")
    g.add_argument("--workers", type=int, metavar="N", help="child processes at once (default: CPUs, at most 4)")
    g.add_argument("--sandbox", choices=("auto", "namespaces", "plain"), default="auto",
                   help="auto: namespaces when the machine allows them (default); plain: limits only")
    g.add_argument("--cover", action="append", default=[], metavar="PATH",
                   help="another path to hide from student code (repeatable)")
    g.add_argument("--keep", action="store_true", help="keep the sandboxes (for debugging the grader)")
    g.add_argument("--json", action="store_true", help="print the outcome as JSON instead of the text report")
    g.set_defaults(func=run_grade)

    s = sub.add_parser("sandbox", help="what the sandbox can enforce on this machine",
                       description="Start one sandboxed child and report: namespaces, network, hidden paths, "
                                   "read-only file system, locked mounts.")
    s.set_defaults(func=run_sandbox)


def run_make(args: argparse.Namespace) -> int:
    from whitted.assignments.make import make_starter

    written = make_starter(args.spec, args.output, args.hidden_out, args.force)
    print(f"starter: {written['starter']} ({len(written['stubbed'])} functions to write: "
          f"{', '.join(f.split(':')[1] for f in written['stubbed'])}; visible scenes: "
          f"{', '.join(written['visible_scenes']) or 'none'})")
    if "hidden" in written:
        print(f"hidden tests and references: {written['hidden']} (staff only; not for students)")
    else:
        print("no hidden folder written (give --hidden-out HDIR for the staff's tests)")
    return 0


def run_grade(args: argparse.Namespace) -> int:
    import json

    from whitted.assignments.grade import grade_submission

    if args.workers is not None and args.workers < 1:
        raise InputError("--workers must be at least 1")
    outcome = grade_submission(args.submission, args.spec, args.output, hidden=args.hidden, workers=args.workers,
                               sandbox=args.sandbox, cover=args.cover, keep=args.keep)
    if args.json:
        print(json.dumps({k: outcome[k] for k in ("score", "max_score", "seconds", "functions", "scenes", "isolation")},
                         indent=2))
    else:
        print(outcome["text"], end="")
        print(f"wrote {args.output}/results.json, {args.output}/report.html")
    return 0


def run_sandbox(args: argparse.Namespace) -> int:
    from whitted.assignments.sandbox import default_cover, probe
    from whitted.assignments.spec import LIMIT_DEFAULTS

    isolation = probe(default_cover())
    print(f"mode: {isolation.mode}")
    for line in isolation.lines(LIMIT_DEFAULTS):
        print(f"  {line}")
    return 0
