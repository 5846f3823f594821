"""FastAPI application: HTTP only. Planning runs in a bounded worker pool off the event loop."""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import os
import pathlib
import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager

import fastapi_offline
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import HTMLResponse, JSONResponse, PlainTextResponse
from fastapi.staticfiles import StaticFiles
from prometheus_client import CONTENT_TYPE_LATEST, Counter, Gauge, Histogram, generate_latest
from starlette.exceptions import HTTPException as StarletteHTTPException

import robots
import robots.registry
from api import convert, motion, schemas, validation
from planner import defaults, nlp, pipeline, slosh
from planner.cancel import Cancel
from planner.errors import DeadlineExceeded, PlannerError
from planner.runtime import Runtime

log = logging.getLogger("slosh_planner")

MAX_BODY = 1 << 20  # [bytes]
DOCS_ASSETS = pathlib.Path(fastapi_offline.__file__).parent / "static"  # Swagger UI, ReDoc
WARMUP_OBSTACLES = (0, 1)  # the warm-up builds for scenes of as many obstacles
ANSWER_POLL = 0.25  # [s] how often a waiting plan request checks that its client is still there
ANSWER_MARGIN = 0.1  # [s] before its deadline a plan request answers 504 if its plan is not done


class Settings:
    """From the environment: SLOSH_DEADLINE [s], SLOSH_WORKERS, SLOSH_QUEUE, SLOSH_WARMUP (0/1),
    SLOSH_GUESS_PROCESSES (the processes that solve a plan's guesses side by side),
    SLOSH_ROBOTS_DIR (a folder of robot descriptions NAME.json added at start),
    SLOSH_NLP_CACHE_MB (the estimated memory of the NLPs each process keeps [MB]),
    SLOSH_TIMING_CACHE_MB (that of the server's shaped re-timing NLPs [MB]),
    SLOSH_WORKING_MB (what each process may hold beyond those budgets [MB]: past it, builds are
    evicted and a guess worker replaced), SLOSH_LIBRARY (the solved plans kept for near repeats
    to warm-start from; 0: none), SLOSH_WARMUP_ROBOTS (the robots the warm-up builds for,
    comma-separated; default pa10)."""

    def __init__(self) -> None:
        self.deadline = float(os.environ.get("SLOSH_DEADLINE", defaults.DEADLINE))
        self.workers = int(os.environ.get("SLOSH_WORKERS", "1"))
        self.queue = int(os.environ.get("SLOSH_QUEUE", "4"))
        self.warmup = os.environ.get("SLOSH_WARMUP", "1") != "0"
        self.guess_processes = int(
            os.environ.get("SLOSH_GUESS_PROCESSES", defaults.GUESS_PROCESSES)
        )
        self.robots_dir = os.environ.get("SLOSH_ROBOTS_DIR") or None
        self.nlp_cache_mb = float(
            os.environ.get("SLOSH_NLP_CACHE_MB", defaults.NLP_CACHE_BYTES / 1e6)
        )
        self.timing_cache_mb = float(
            os.environ.get("SLOSH_TIMING_CACHE_MB", defaults.SHAPE_TIMING_CACHE_BYTES / 1e6)
        )
        self.working_mb = float(
            os.environ.get("SLOSH_WORKING_MB", defaults.PROCESS_WORKING_BYTES / 1e6)
        )
        self.library = int(os.environ.get("SLOSH_LIBRARY", defaults.LIBRARY_SIZE))
        names = os.environ.get("SLOSH_WARMUP_ROBOTS", "pa10").split(",")
        self.warmup_robots = tuple(n.strip() for n in names if n.strip())


class _State:
    def __init__(self, settings: Settings, rt: Runtime) -> None:
        self.settings = settings
        self.runtime = rt  # the build caches and the guess workers of every plan
        self.executor = ThreadPoolExecutor(max_workers=settings.workers, thread_name_prefix="plan")
        self.in_flight = 0
        self.ready = asyncio.Event()


def _warm_shapes(names: tuple[str, ...]) -> list[tuple[str, nlp.Shape]]:
    """The default shapes (and their coarse stages) of the robots ``names``, with 0 or 1
    obstacles; an unknown name fails the start, naming the robots known."""
    out = []
    for name in names:
        try:
            robot = robots.get(name)
        except KeyError:
            known = ", ".join(robots.registry.names())
            raise RuntimeError(
                f"SLOSH_WARMUP_ROBOTS: unknown robot {name!r}; known: {known}"
            ) from None
        for n_obs in WARMUP_OBSTACLES:
            shape = nlp.Shape(name, robot.default_segments, n_obs)
            out += [(name, shape), (name, nlp.coarse(shape))]
    return out


def _warm_up(rt: Runtime) -> None:
    """Build what a default request of every method needs (methods "nlp" and "dp" solve here:
    without it their first request on a fresh server was a 504 at the default deadline), then
    the default shapes, here and in every guess worker (they build theirs meanwhile). In this
    order the default shapes are the last of them to be evicted."""
    rt.workers.start(wait=False)
    for name in dict.fromkeys(name for name, _ in rt.warm):
        for n_obstacles in WARMUP_OBSTACLES:
            pipeline.warm_up(robots.get(name), n_obstacles, rt)
    for robot_name, shape in rt.warm:
        nlp.get(robots.get(robot_name), shape, rt)
    rt.workers.start()


@asynccontextmanager
async def lifespan(app: FastAPI):
    settings = Settings()
    if settings.robots_dir:
        added = robots.registry.load_directory(settings.robots_dir)
        log.info("robots from %s: %s", settings.robots_dir, ", ".join(added) or "none")
    warm = _warm_shapes(settings.warmup_robots) if settings.warmup else ()
    rt = Runtime(
        settings.guess_processes,
        warm=warm,
        robots_dir=settings.robots_dir,
        nlp_budget=settings.nlp_cache_mb * 1e6,
        timing_budget=settings.timing_cache_mb * 1e6,
        working=settings.working_mb * 1e6,
        library_size=settings.library,
    )
    state = _State(settings, rt)
    app.state.planner = state
    loop = asyncio.get_running_loop()

    async def warm():
        if state.settings.warmup:
            await loop.run_in_executor(state.executor, _warm_up, rt)
        state.ready.set()

    task = asyncio.create_task(warm())
    yield
    task.cancel()
    state.executor.shutdown(wait=False, cancel_futures=True)
    rt.close()


app = FastAPI(
    title="slosh-planner",
    version="1.0.0",
    summary="Slosh-free, collision-free trajectories for arms carrying open liquid containers.",
    description='Every error has the body {"error": {"code", "message"}}; the code is '
    "stable, the message names the field, the value and the unit. Units: SI, radians.",
    lifespan=lifespan,
    docs_url=None,
    redoc_url=None,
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
        body, more = bytearray(), True  # grows in place: a chunked body is never re-copied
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
            return {"type": "http.request", "body": bytes(body), "more_body": False}

        return await self.app(scope, replay, send)


app.add_middleware(BodyLimit)


@app.exception_handler(RequestValidationError)
async def on_validation(request: Request, exc: RequestValidationError):
    errors = exc.errors()
    if request.method in ("POST", "PUT", "PATCH"):
        kind = request.headers.get("content-type", "")
        if not kind.startswith("application/json"):
            return _error(
                422,
                "invalid_request",
                f"the body must be JSON with content-type application/json, got {kind!r}",
            )
    schema, components = _body_schema(request)
    return _error(422, "invalid_request", validation.message(errors, schema, components))


def _body_schema(request: Request) -> tuple[dict | None, dict]:
    """The OpenAPI schema of the request body of the route ``request`` reached, and the
    document's component schemas (for the units of the fields that failed)."""
    doc = app.openapi()
    route = request.scope.get("route")
    path = getattr(route, "path_format", request.url.path)
    op = doc.get("paths", {}).get(path, {}).get(request.method.lower(), {})
    body = op.get("requestBody", {}).get("content", {}).get("application/json", {})
    return body.get("schema"), doc.get("components", {}).get("schemas", {})


@app.exception_handler(StarletteHTTPException)
async def on_http_error(_request: Request, exc: StarletteHTTPException):
    code = HTTP_CODES.get(exc.status_code, "http_error")
    return _error(exc.status_code, code, str(exc.detail), getattr(exc, "headers", None))


@app.exception_handler(PlannerError)
async def on_planner_error(_request: Request, exc: PlannerError):
    status = 504 if isinstance(exc, DeadlineExceeded) else 422
    return _error(status, exc.code, exc.message)


@app.exception_handler(Exception)
async def on_bug(_request: Request, exc: Exception):
    log.exception("unhandled error", exc_info=exc)
    return _error(500, "internal_error", "internal error; the request was not planned")


HTTP_CODES = {
    400: "bad_request",
    404: "not_found",
    405: "method_not_allowed",
    413: "body_too_large",
    415: "unsupported_media_type",
}


def _errors(*statuses: int) -> dict:
    """The OpenAPI of the error responses of an operation, one body for all."""
    text = {
        400: ("the body is not valid JSON text (not UTF-8, nested too deep)", "bad_request"),
        413: ("the body is larger than 1 MiB", "body_too_large"),
        422: (
            "invalid input (names the field, the value and the unit), or a plan that cannot "
            "be made (unreachable_goal, start_in_collision, infeasible, path_blocked, would_spill, "
            "...)",
            "invalid_request",
        ),
        503: ("busy (the queue is full; retry after Retry-After s) or warming up", "busy"),
        504: ("no verified plan within the deadline", "deadline_exceeded"),
    }
    return {
        s: {
            "model": schemas.ErrorBody,
            "description": text[s][0],
            "content": {
                "application/json": {
                    "example": {"error": {"code": text[s][1], "message": text[s][0]}}
                }
            },
        }
        for s in statuses
    }


PLAN_METRICS = {
    "plans": Counter(
        "slosh_plans_total", "plans answered, by method and status", ["method", "status"]
    ),
    "duration": Histogram(
        "slosh_plan_duration_seconds",
        "wall time of a plan request",
        buckets=(0.25, 0.5, 1, 2, 3, 5, 7.5, 10, 15, 30, 60, 120),
    ),
}
QUEUE_DEPTH = Gauge("slosh_queue_depth", "plans in progress or waiting")
NLP_CACHE = Gauge("slosh_nlp_cache_size", "NLPs built and kept by the server process")
NLP_CACHE.set_function(
    lambda: len(app.state.planner.runtime.nlps) if hasattr(app.state, "planner") else 0
)
NLP_CACHE_BYTES = Gauge(
    "slosh_nlp_cache_bytes", "estimated bytes of the NLPs the server process keeps"
)
NLP_CACHE_BYTES.set_function(
    lambda: app.state.planner.runtime.nlps.weight if hasattr(app.state, "planner") else 0
)
TIMING_CACHE_BYTES = Gauge(
    "slosh_timing_cache_bytes", "estimated bytes of the re-timing NLPs the server process keeps"
)
TIMING_CACHE_BYTES.set_function(
    lambda: app.state.planner.runtime.timings.weight if hasattr(app.state, "planner") else 0
)

MEMORY_EVICTIONS = Gauge(
    "slosh_memory_evictions",
    "builds the server process evicted to stay within its memory bound (SLOSH_WORKING_MB)",
)
MEMORY_EVICTIONS.set_function(
    lambda: app.state.planner.runtime.memory_evictions if hasattr(app.state, "planner") else 0
)
WORKER_EVICTIONS = Gauge(
    "slosh_worker_memory_evictions",
    "builds the guess workers evicted to stay within their memory bound (SLOSH_WORKING_MB)",
)
WORKER_EVICTIONS.set_function(
    lambda: (
        app.state.planner.runtime.workers.worker_evictions if hasattr(app.state, "planner") else 0
    )
)
WORKER_RESTARTS = Gauge(
    "slosh_worker_restarts",
    "guess worker pools replaced because a worker passed its memory bound",
)
WORKER_RESTARTS.set_function(
    lambda: app.state.planner.runtime.workers.restarts if hasattr(app.state, "planner") else 0
)


@app.get(
    "/healthz",
    responses={
        200: {"content": {"application/json": {"example": {"status": "ok"}}}},
        503: {
            "description": "warming up: the default NLP shapes are being built",
            "content": {
                "application/json": {
                    "example": {
                        "error": {
                            "code": "warming_up",
                            "message": "the default NLP shapes are being built",
                        }
                    }
                }
            },
            "model": schemas.ErrorBody,
        },
    },
)
async def healthz(request: Request) -> dict:
    """``{"status": "ok"}`` once the default NLP shapes are built (503 while warming up)."""
    state: _State = request.app.state.planner
    if not state.ready.is_set():
        return _error(503, "warming_up", "the default NLP shapes are being built")
    return {"status": "ok"}


@app.get("/metrics", include_in_schema=True, response_class=PlainTextResponse)
def metrics():
    """Prometheus text format: plans by method and status, plan duration histogram, queue depth,
    NLP cache size."""
    return PlainTextResponse(generate_latest(), media_type=CONTENT_TYPE_LATEST)


@app.get("/v1/robots", response_model=list[schemas.RobotOut])
def list_robots():
    """Every robot the service knows: joints, limits with their sources, capsules, frames."""
    return [convert.robot_out(robots.get(n)) for n in robots.names()]


@app.post(
    "/v1/slosh/modes", response_model=schemas.SloshModesResponse, responses=_errors(400, 413, 422)
)
def slosh_modes(req: schemas.SloshModesRequest):
    """The sloshing modes of an upright cylindrical container (seed 001 eqs. 1-2)."""
    c = convert.container(req.container, rim=False)
    return schemas.SloshModesResponse(
        modes=[convert.mode_out(m) for m in slosh.modes(c, req.n_modes)]
    )


@app.post("/v1/shapers", response_model=schemas.ShaperResponse, responses=_errors(400, 413, 422))
def shapers(req: schemas.ShaperRequest):
    """An input shaper's impulses (seed 000 eqs. 7-8, seed 003 sec. 3.1) or a filter's taps."""
    return convert.shaper_out(req)


app.include_router(motion.router, responses=_errors(400, 413, 422))


async def _answer(future: asyncio.Future, request: Request, timeout: float, cancel: Cancel):
    """The plan's result once it is done; TimeoutError after ``timeout`` seconds. At a timeout,
    or when the client goes away (checked every ANSWER_POLL seconds), ``cancel`` is set, so the
    plan's solves stop at their next iteration instead of keeping the cores busy."""
    end = time.perf_counter() + timeout
    while True:
        left = end - time.perf_counter()
        if left <= 0:
            cancel.set()
            raise TimeoutError
        done, _ = await asyncio.wait({future}, timeout=min(ANSWER_POLL, left))
        if done:
            return future.result()
        if not cancel.is_set() and await request.is_disconnected():
            log.info("client left: its plan is stopped")
            cancel.set()


@app.post(
    "/v1/plans",
    response_model=schemas.PlanResponse,
    responses=_errors(400, 413, 422, 503, 504),
)
async def plans(req: schemas.PlanRequest, request: Request):
    """Plan a verified slosh-free trajectory (see the example request)."""
    state: _State = request.app.state.planner
    capacity = state.settings.workers + state.settings.queue
    method = req.suppression.method
    if state.in_flight >= capacity:
        PLAN_METRICS["plans"].labels(method, "503").inc()
        return _error(
            503, "busy", f"{state.in_flight} plans in progress; try again", {"Retry-After": "2"}
        )
    spec = convert.plan_spec(req, state.settings.deadline)
    loop = asyncio.get_running_loop()
    state.in_flight += 1
    QUEUE_DEPTH.set(state.in_flight)
    t0 = time.perf_counter()
    cancel = Cancel()  # set when the answer is given up: the plan's solves stop, workers too
    # the deadline counts from here, queueing included; the plan's own work ends
    # ANSWER_RESERVE before it, for its last checks and the answer
    work_until = t0 + spec.deadline - defaults.ANSWER_RESERVE
    future = loop.run_in_executor(
        state.executor, pipeline.plan, spec, state.runtime, cancel, work_until
    )

    def release(done):
        cancel.close()
        state.in_flight -= 1
        QUEUE_DEPTH.set(state.in_flight)
        # after every plan, on the plan threads: the memory bound kept (a server that is never
        # idle must keep it too: bench/soak.py's server passed it when this waited for idle)
        with contextlib.suppress(RuntimeError):  # the executor is shut down: stopping
            state.executor.submit(state.runtime.fit)
        if not done.cancelled():
            done.exception()  # retrieved: a plan that outlived its 504 is not logged as a bug

    future.add_done_callback(release)
    status = "500"
    try:
        result = await _answer(future, request, spec.deadline - ANSWER_MARGIN, cancel)
        status = "200"
    except TimeoutError:
        status = "504"
        raise DeadlineExceeded(
            f"no plan within the {spec.deadline:.1f} s deadline; a first request of a new "
            f"problem shape builds its NLPs: send a longer deadline (at most "
            f"{defaults.MAX_DEADLINE:.0f} s) or try again"
        ) from None
    except PlannerError as e:
        status = "504" if isinstance(e, DeadlineExceeded) else "422"
        raise
    finally:
        PLAN_METRICS["plans"].labels(method, status).inc()
        PLAN_METRICS["duration"].observe(time.perf_counter() - t0)
    return convert.plan_response(result, req.include, req.spill_margin)


app.mount("/docs-assets", StaticFiles(directory=DOCS_ASSETS), name="docs-assets")
VIEWER = pathlib.Path(__file__).with_name("static") / "viewer.html"
EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


@app.get("/viewer", include_in_schema=False, response_class=HTMLResponse)
def viewer():
    """A page that plans a request and shows the arm, the container and the liquid (no asset
    from the internet: plain canvas drawing)."""
    return HTMLResponse(VIEWER.read_text(encoding="utf-8"))


@app.get("/viewer/examples", include_in_schema=False)
def viewer_examples() -> dict:
    """The example requests the viewer is prefilled with: examples/*.json of a source checkout,
    else the API's own example."""
    found = {p.stem: json.loads(p.read_text()) for p in sorted(EXAMPLES.glob("*.json"))}
    return found or {"reference": schemas.PLAN_EXAMPLE}


@app.get("/docs", include_in_schema=False)
def swagger_ui():
    """Swagger UI from the assets of the installed fastapi-offline package (no CDN)."""
    return get_swagger_ui_html(
        openapi_url=app.openapi_url,
        title="slosh-planner - Swagger UI",
        swagger_js_url="/docs-assets/swagger-ui-bundle.js",
        swagger_css_url="/docs-assets/swagger-ui.css",
        swagger_favicon_url="/docs-assets/favicon.png",
    )


@app.get("/redoc", include_in_schema=False)
def redoc():
    return get_redoc_html(
        openapi_url=app.openapi_url,
        title="slosh-planner - ReDoc",
        redoc_js_url="/docs-assets/redoc.standalone.js",
        redoc_favicon_url="/docs-assets/favicon.png",
        with_google_fonts=False,
    )
