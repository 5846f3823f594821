"""FastAPI application: HTTP only. Planning runs in a bounded worker pool off the event loop."""

from __future__ import annotations

import asyncio
import logging
import os
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

import robots
import robots.registry
from api import convert, schemas
from planner import defaults, nlp, pipeline, slosh, workers
from planner.errors import DeadlineExceeded, PlannerError

log = logging.getLogger("slosh_planner")

MAX_BODY = 1 << 20  # [bytes]
WARMUP_SHAPES = ((defaults.SEGMENTS, 0), (defaults.SEGMENTS, 1))


class Settings:
    """From the environment: SLOSH_DEADLINE [s], SLOSH_WORKERS, SLOSH_QUEUE, SLOSH_WARMUP (0/1),
    SLOSH_GUESS_PROCESSES (the processes that solve a plan's guesses side by side),
    SLOSH_ROBOTS_DIR (a folder of robot descriptions NAME.json added at start)."""

    def __init__(self) -> None:
        self.deadline = float(os.environ.get("SLOSH_DEADLINE", defaults.DEADLINE))
        self.workers = int(os.environ.get("SLOSH_WORKERS", "1"))
        self.queue = int(os.environ.get("SLOSH_QUEUE", "4"))
        self.warmup = os.environ.get("SLOSH_WARMUP", "1") != "0"
        self.guess_processes = int(
            os.environ.get("SLOSH_GUESS_PROCESSES", defaults.GUESS_PROCESSES)
        )
        self.robots_dir = os.environ.get("SLOSH_ROBOTS_DIR") or None


class _State:
    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.executor = ThreadPoolExecutor(max_workers=settings.workers, thread_name_prefix="plan")
        self.in_flight = 0
        self.ready = asyncio.Event()


def _warm_shapes() -> list[tuple[str, nlp.Shape]]:
    out = []
    for n, n_obs in WARMUP_SHAPES:
        shape = nlp.Shape("pa10", n, n_obs)
        out += [("pa10", shape), ("pa10", nlp.coarse(shape))]
    return out


def _warm_up() -> None:
    """Build the default shapes here and in every guess worker (they build theirs meanwhile)."""
    workers.start(wait=False)
    for robot_name, shape in _warm_shapes():
        nlp.get(robots.get(robot_name), shape)
    workers.start()


@asynccontextmanager
async def lifespan(app: FastAPI):
    state = _State(Settings())
    app.state.planner = state
    if state.settings.robots_dir:
        added = robots.registry.load_directory(state.settings.robots_dir)
        log.info("robots from %s: %s", state.settings.robots_dir, ", ".join(added) or "none")
    warm = _warm_shapes() if state.settings.warmup else ()
    workers.configure(
        state.settings.guess_processes, warm=warm, robots_dir=state.settings.robots_dir
    )
    loop = asyncio.get_running_loop()

    async def warm():
        if state.settings.warmup:
            await loop.run_in_executor(state.executor, _warm_up)
        state.ready.set()

    task = asyncio.create_task(warm())
    yield
    task.cancel()
    state.executor.shutdown(wait=False, cancel_futures=True)
    workers.shutdown()


app = FastAPI(
    title="slosh-planner",
    version="1.0.0",
    summary="Slosh-free, collision-free trajectories for arms carrying open liquid containers.",
    lifespan=lifespan,
)


def _error(status: int, code: str, message: str, headers: dict | None = None) -> JSONResponse:
    return JSONResponse(
        status_code=status, content={"error": {"code": code, "message": message}}, headers=headers
    )


class BodyLimit:
    """ASGI middleware: a request body of more than ``limit`` bytes gets 413, whether it comes
    with a Content-Length or chunked (read here, then handed on whole)."""

    def __init__(self, app, limit: int = MAX_BODY) -> None:
        self.app, self.limit = app, limit

    def _too_large(self):
        return _error(413, "body_too_large", f"request body must be at most {self.limit} bytes")

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = dict(scope["headers"])
        length = headers.get(b"content-length")
        if length is not None:
            if not length.isdigit() or int(length) > self.limit:
                return await self._too_large()(scope, receive, send)
            return await self.app(scope, receive, send)
        if scope["method"] not in ("POST", "PUT", "PATCH"):
            return await self.app(scope, receive, send)
        body, more = b"", True
        while more:
            message = await receive()
            if message["type"] == "http.disconnect":
                return None
            body += message.get("body", b"")
            more = message.get("more_body", False)
            if len(body) > self.limit:
                return await self._too_large()(scope, receive, send)
        replayed = False

        async def replay():
            nonlocal replayed
            if replayed:
                return await receive()
            replayed = True
            return {"type": "http.request", "body": body, "more_body": False}

        return await self.app(scope, replay, send)


app.add_middleware(BodyLimit)


def _describe(err: dict) -> str:
    loc = ".".join(str(p) for p in err.get("loc", ()) if p != "body") or "body"
    got = repr(err.get("input"))
    got = got if len(got) <= 80 else got[:77] + "..."
    return f"{loc}: {err.get('msg', 'invalid')} (got {got})"


@app.exception_handler(RequestValidationError)
async def on_validation(_request: Request, exc: RequestValidationError):
    errors = exc.errors()
    message = "; ".join(_describe(e) for e in errors[:5])
    if len(errors) > 5:
        message += f"; and {len(errors) - 5} more"
    return _error(422, "invalid_request", message)


@app.exception_handler(PlannerError)
async def on_planner_error(_request: Request, exc: PlannerError):
    status = 504 if isinstance(exc, DeadlineExceeded) else 422
    return _error(status, exc.code, exc.message)


@app.exception_handler(Exception)
async def on_bug(_request: Request, exc: Exception):
    log.exception("unhandled error", exc_info=exc)
    return _error(500, "internal_error", "internal error; the request was not planned")


@app.get("/healthz")
async def healthz(request: Request):
    """``{"status": "ok"}`` once the default NLP shapes are built (503 while warming up)."""
    state: _State = request.app.state.planner
    if not state.ready.is_set():
        return JSONResponse(status_code=503, content={"status": "warming_up"})
    return {"status": "ok"}


@app.get("/v1/robots", response_model=list[schemas.RobotOut])
def list_robots():
    return [convert.robot_out(robots.get(n)) for n in robots.names()]


@app.post("/v1/slosh/modes", response_model=schemas.SloshModesResponse)
def slosh_modes(req: schemas.SloshModesRequest):
    c = convert.container(req.container, rim=False)
    return schemas.SloshModesResponse(
        modes=[convert.mode_out(m) for m in slosh.modes(c, req.n_modes)]
    )


@app.post("/v1/shapers", response_model=schemas.ShaperResponse)
def shapers(req: schemas.ShaperRequest):
    return convert.shaper_out(req)


@app.post(
    "/v1/plans",
    response_model=schemas.PlanResponse,
    responses={
        422: {
            "model": schemas.ErrorBody,
            "description": "invalid, unreachable or infeasible request",
        },
        503: {"model": schemas.ErrorBody, "description": "queue full; retry after Retry-After s"},
        504: {"model": schemas.ErrorBody, "description": "deadline exceeded"},
    },
)
async def plans(req: schemas.PlanRequest, request: Request):
    """Plan a verified slosh-free trajectory (see the example request)."""
    state: _State = request.app.state.planner
    capacity = state.settings.workers + state.settings.queue
    if state.in_flight >= capacity:
        return _error(
            503, "busy", f"{state.in_flight} plans in progress; try again", {"Retry-After": "2"}
        )
    spec = convert.plan_spec(req, state.settings.deadline)
    loop = asyncio.get_running_loop()
    state.in_flight += 1
    future = loop.run_in_executor(state.executor, pipeline.plan, spec)

    def release(_f):
        state.in_flight -= 1

    future.add_done_callback(release)
    try:
        # queueing time counts against the deadline too; a little grace for the last check
        result = await asyncio.wait_for(asyncio.shield(future), timeout=spec.deadline + 1.0)
    except TimeoutError:
        raise DeadlineExceeded(f"no plan within the {spec.deadline:.1f} s deadline") from None
    return convert.plan_response(result)
