"""Command line: ``slosh-planner serve``, ``slosh-planner plan REQUEST.json`` and
``slosh-planner motion-law REQUEST.json``."""

from __future__ import annotations

import argparse
import json
import sys

from pydantic import ValidationError


def _serve(args) -> int:
    import os

    import uvicorn

    os.environ.setdefault("SLOSH_DEADLINE", str(args.deadline))
    uvicorn.run("api.app:app", host=args.host, port=args.port, workers=args.workers)
    return 0


def _run(args, parse, solve, render) -> int:
    """Read the request (a file or -), parse, solve, print the response or the error JSON;
    exit status 0, 1 (the planner refused it) or 2 (unreadable or invalid request)."""
    from planner.errors import PlannerError

    try:
        text = (
            sys.stdin.read() if args.request == "-" else open(args.request, encoding="utf-8").read()
        )
        req = parse(text)
        result = solve(req)
    except OSError as e:
        print(json.dumps({"error": {"code": "io_error", "message": str(e)}}))
        return 2
    except ValidationError as e:
        msg = "; ".join(f"{'.'.join(map(str, x['loc']))}: {x['msg']}" for x in e.errors()[:5])
        print(json.dumps({"error": {"code": "invalid_request", "message": msg}}))
        return 2
    except PlannerError as e:
        print(json.dumps({"error": {"code": e.code, "message": e.message}}))
        return 1
    print(render(req, result).model_dump_json(indent=args.indent))
    return 0


def _plan(args) -> int:
    from api import convert, schemas
    from planner import pipeline

    return _run(
        args,
        schemas.PlanRequest.model_validate_json,
        lambda req: _planned(pipeline, convert.plan_spec(req, args.deadline)),
        lambda req, result: convert.plan_response(result, req.include, req.spill_margin),
    )


def _planned(pipeline, spec):
    """The plan of ``spec`` in this one-shot process, with the NLPs that refine its candidates
    built first (a server builds them at its warm-up or in the background)."""
    if pipeline.refines(spec.suppression.method):
        robot, _ = pipeline.robot_of(spec.robot)
        pipeline.build_refinement(robot, spec)
    return pipeline.plan(spec)


def _motion_law(args) -> int:
    from api import motion
    from planner.motion import design

    return _run(
        args,
        motion.MotionLawRequest.model_validate_json,
        lambda req: design.design(motion.spec_of(req)),
        motion.response_of,
    )


def single_threaded_blas() -> None:
    """One BLAS/OpenMP thread unless the caller chose otherwise: the NLP's sparse linear algebra
    (MUMPS) is small and fast single-threaded, and threaded BLAS on a 2-core machine only spins
    (measured: ~10x the system time, no wall-time gain). Effective only before numpy is first
    imported, so the entry points call it first; the worker processes inherit it."""
    import os

    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def main(argv: list[str] | None = None) -> int:
    single_threaded_blas()
    from planner import defaults

    fmt = argparse.ArgumentDefaultsHelpFormatter
    p = argparse.ArgumentParser(prog="slosh-planner", description=__doc__, formatter_class=fmt)
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("serve", help="run the HTTP API", formatter_class=fmt)
    s.add_argument("--host", default="127.0.0.1", help="address to listen on")
    s.add_argument("--port", type=int, default=8000, help="port to listen on")
    s.add_argument("--workers", type=int, default=1, help="server processes")
    s.add_argument(
        "--deadline",
        type=float,
        default=defaults.DEADLINE,
        help="default per-request deadline [s] (SLOSH_DEADLINE); a request's own wins",
    )
    s.set_defaults(func=_serve)
    pl = sub.add_parser(
        "plan", help="plan one request and print the response JSON", formatter_class=fmt
    )
    pl.add_argument("request", help="request JSON file, or - for standard input")
    pl.add_argument(
        "--deadline",
        type=float,
        default=defaults.DEADLINE,
        help="deadline [s] when the request has none (the server's default too); this "
        "process builds every NLP it needs, so a first plan may want more",
    )
    pl.add_argument("--indent", type=int, default=None, help="indent the JSON by this many")
    pl.set_defaults(func=_plan)
    ml = sub.add_parser(
        "motion-law",
        help="design a container motion without a robot (POST /v1/motion-laws) and print it",
        formatter_class=fmt,
    )
    ml.add_argument("request", help="request JSON file, or - for standard input")
    ml.add_argument("--indent", type=int, default=None, help="indent the JSON by this many")
    ml.set_defaults(func=_motion_law)
    args = p.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
