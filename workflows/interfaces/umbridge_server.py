"""``lvstab serve``: the FE model as a UM-Bridge server, for any UM-Bridge client (UQLab,
MUQ, QMCPy, Julia, R, the ``umbridge`` Python package).

The UM-Bridge protocol (HTTP + JSON, protocol version 1.0: ``GET /Info``, ``POST
/ModelInfo``, ``/InputSizes``, ``/OutputSizes``, ``/Evaluate``, ``/Gradient``,
``/ApplyJacobian``) with one model, ``onset``:

- input: one vector, the campaign's inputs in order (:attr:`Served.names`);
- outputs: ``[onset]`` (the onset Mach; a censored run at its sweep's end, a failed
  solve at its start) and ``[censored, at_start, failed]`` (0 or 1 each);
- ``Gradient`` / ``ApplyJacobian`` of the onset: its own ``dM*/dtheta``
  (:mod:`fem.flight.search.gradient`), refused with a UM-Bridge error where it is undefined
  (censored, at the start, failed).

Concurrent requests are collected for up to :data:`WINDOW` seconds (or
:data:`BATCH` of them) and computed as one call of the kernel
(:class:`workflows.campaigns.api.Evaluator`, in this process or on a dask cluster). Every request
is validated before it is queued (a JSON body of at most :data:`MAX_BODY` bytes, the
model's name, the vector's size, finite numbers inside each marginal's support and
positive where the kernel needs it); a bad one gets a UM-Bridge error (HTTP 400) and
the server goes on. At most :data:`MAX_PENDING` requests wait at once (then 503):
memory stays bounded. The server binds the loopback address unless told otherwise
(UM-Bridge has no authentication), and stops cleanly on SIGTERM or SIGINT.
"""

import asyncio
import functools
import json
import math
import signal
import sys
import threading
from dataclasses import dataclass, field

import numpy as np

from fem.flight.ascent.parameters import NAMES
from lvstab.errors import InputError
from uq.distributions import LogNormal, TruncNormal, Uniform
from workflows.campaigns.api import Evaluator
from workflows.campaigns.columns import gradient_column
from workflows.campaigns.config import CampaignConfig

PROTOCOL = 1.0
MODEL = "onset"
MAX_BODY = 64 * 1024  # bytes of a request: a parameter vector is a few hundred
MAX_PENDING = 1024  # requests waiting at once; more get HTTP 503
BATCH = 64  # requests per kernel call at most
WINDOW = 0.05  # seconds a batch waits for more requests
LOOPBACK = ("127.0.0.1", "localhost", "::1")


def bounds(config: CampaignConfig) -> list[tuple[float, float]]:
    """Each input's allowed interval: its marginal's support, and positive for the five
    named parameters (the kernel's scales and chamber pressure)."""
    out = []
    for name, m in zip(config.space.names, config.space.marginals, strict=True):
        lo, hi = -math.inf, math.inf
        if isinstance(m, Uniform | TruncNormal):
            lo, hi = m.low, m.high
        elif isinstance(m, LogNormal):
            lo = 0.0
        if name in NAMES:
            lo = max(lo, 0.0)
        out.append((lo, hi))
    return out


def check_model(body: dict) -> None:
    """:class:`RequestError` unless the request names the served model."""
    if body.get("name") != MODEL:
        raise RequestError("ModelNotFound", f"Model {body.get('name')!r} not found! "
                           f"The following are available: [{MODEL!r}].")


class RequestError(Exception):
    """A request refused: the UM-Bridge error ``kind`` and a message."""

    def __init__(self, kind: str, message: str, status: int = 400) -> None:
        super().__init__(message)
        self.kind, self.status = kind, status


@dataclass
class _Job:
    x: np.ndarray
    gradients: bool
    future: asyncio.Future


@dataclass
class Stats:
    """What the server has done: requests answered, kernel calls, refusals."""

    requests: int = 0
    batches: int = 0
    refused: int = 0
    largest_batch: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)


class Served:
    """The ``onset`` model of a campaign's vehicle, with the batching queue."""

    def __init__(self, config: CampaignConfig, *, client: object | None = None,
                 window: float = WINDOW, batch: int = BATCH) -> None:
        self.evaluator = Evaluator(config, client=client)
        self.names = self.evaluator.names
        self.bounds = bounds(self.evaluator.config)
        self.start = float(self.evaluator.mach["min"])
        self.window, self.batch = window, batch
        self.stats = Stats()
        self.queue: asyncio.Queue | None = None

    def check(self, body: dict, *, derivative: bool = False) -> np.ndarray:
        """The request's parameter vector, or :class:`RequestError`."""
        check_model(body)
        inputs = body.get("input")
        d = len(self.names)
        if (not isinstance(inputs, list) or len(inputs) != 1 or not isinstance(inputs[0], list)
                or len(inputs[0]) != d):
            raise RequestError("InvalidInput", f"input: expected one vector of {d} numbers "
                               f"({', '.join(self.names)})")
        try:
            x = np.array(inputs[0], dtype=float)
        except (TypeError, ValueError):
            raise RequestError("InvalidInput", "input: expected numbers") from None
        if not np.all(np.isfinite(x)):
            raise RequestError("InvalidInput", "input: expected finite numbers")
        for name, value, (lo, hi) in zip(self.names, x, self.bounds, strict=True):
            if not ((value > lo if lo == 0.0 else value >= lo) and value <= hi):
                raise RequestError("InvalidInput", f"input: {name} = {value:g} is outside "
                                   f"({lo:g}, {hi:g})")
        if derivative:
            if body.get("outWrt") not in (0, 1) or body.get("inWrt") != 0:
                raise RequestError("InvalidInput", "outWrt: expected 0 (the onset) or 1 "
                                   "(the flags); inWrt: expected 0")
            key = "sens" if "sens" in body else "vec"
            size = 1 if key == "sens" and body["outWrt"] == 0 else (
                3 if key == "sens" else d)
            vector = body.get(key)
            if (not isinstance(vector, list) or len(vector) != size
                    or not all(isinstance(v, int | float) and math.isfinite(v) for v in vector)):
                raise RequestError("InvalidInput", f"{key}: expected {size} finite numbers")
        return x

    async def compute(self, x: np.ndarray, gradients: bool) -> dict:
        """One row's result (queued and computed with the others that arrive with it)."""
        future = asyncio.get_running_loop().create_future()
        try:
            self.queue.put_nowait(_Job(x, gradients, future))
        except asyncio.QueueFull:
            raise RequestError("Busy", f"more than {MAX_PENDING} requests waiting; retry "
                               f"later", status=503) from None
        return await future

    async def batcher(self) -> None:
        """Collect jobs for up to ``window`` seconds (or ``batch`` of them), compute
        them in one kernel call off the event loop, resolve their futures."""
        loop = asyncio.get_running_loop()
        while True:
            jobs = [await self.queue.get()]
            deadline = loop.time() + self.window
            while len(jobs) < self.batch:
                try:
                    jobs.append(await asyncio.wait_for(self.queue.get(),
                                                       max(deadline - loop.time(), 0)))
                except TimeoutError:
                    break
            gradients = any(j.gradients for j in jobs)
            x = np.stack([j.x for j in jobs])
            try:
                frame = await loop.run_in_executor(
                    None, functools.partial(self.evaluator, x, gradients=gradients))
            except Exception as exc:  # the kernel isolates bad samples: this is the rest
                for j in jobs:
                    if not j.future.done():
                        j.future.set_exception(RequestError(
                            "InternalError", f"{type(exc).__name__}: {exc}"[:300], 500))
                continue
            with self.stats.lock:
                self.stats.batches += 1
                self.stats.largest_batch = max(self.stats.largest_batch, len(jobs))
            for j, (_, row) in zip(jobs, frame.iterrows(), strict=True):
                if not j.future.done():
                    j.future.set_result(row.to_dict())

    def outputs(self, row: dict) -> list[list[float]]:
        """UM-Bridge's outputs of a result row."""
        failed = row["status"] != "ok"
        onset = self.start if failed else float(
            row["end_mach"] if row["censored"] else row["onset_mach"])
        return [[onset], [float(bool(row["censored"]) and not failed),
                          float(bool(row["at_start"])), float(failed)]]

    def gradient(self, row: dict) -> np.ndarray:
        """``dM*/dtheta`` of a row (`d`), or :class:`RequestError` where undefined."""
        g = np.array([row.get(gradient_column(n), np.nan) for n in self.names], dtype=float)
        if not np.all(np.isfinite(g)):
            raise RequestError("InvalidInput", "no gradient here: the onset is censored, "
                               "at the sweep's start or failed (no crossing to differentiate)")
        return g


def make_app(served: Served):
    """The aiohttp application of the UM-Bridge routes."""
    from aiohttp import web

    def error(exc: RequestError):
        with served.stats.lock:
            served.stats.refused += 1
        return web.json_response({"error": {"type": exc.kind, "message": str(exc)}},
                                 status=exc.status)

    async def body_of(request) -> dict:
        try:
            data = json.loads(await request.read(), parse_constant=lambda c: float("nan"))
        except (ValueError, UnicodeDecodeError):
            raise RequestError("InvalidInput", "the request body is not JSON") from None
        if not isinstance(data, dict):
            raise RequestError("InvalidInput", "the request body is not a JSON object")
        return data

    def route(handler):
        async def wrapped(request):
            try:
                return await handler(request)
            except RequestError as exc:
                return error(exc)
        return wrapped

    @route
    async def info(request):
        return web.json_response({"protocolVersion": PROTOCOL, "models": [MODEL]})

    @route
    async def model_info(request):
        check_model(await body_of(request))
        return web.json_response({"support": {"Evaluate": True, "Gradient": True,
                                              "ApplyJacobian": True, "ApplyHessian": False}})

    @route
    async def input_sizes(request):
        check_model(await body_of(request))
        return web.json_response({"inputSizes": [len(served.names)]})

    @route
    async def output_sizes(request):
        check_model(await body_of(request))
        return web.json_response({"outputSizes": [1, 3]})

    async def answer(body: dict, gradients: bool) -> dict:
        row = await served.compute(served.check(body, derivative=gradients), gradients)
        with served.stats.lock:
            served.stats.requests += 1
        return row

    @route
    async def evaluate(request):
        body = await body_of(request)
        return web.json_response({"output": served.outputs(await answer(body, False))})

    @route
    async def gradient(request):
        body = await body_of(request)
        row = await answer(body, True)
        if body["outWrt"] == 1:  # the flags: piecewise constant
            return web.json_response({"output": [0.0] * len(served.names)})
        g = served.gradient(row) * float(body["sens"][0])
        return web.json_response({"output": g.tolist()})

    @route
    async def apply_jacobian(request):
        body = await body_of(request)
        row = await answer(body, True)
        if body["outWrt"] == 1:
            return web.json_response({"output": [0.0, 0.0, 0.0]})
        value = float(served.gradient(row) @ np.asarray(body["vec"], dtype=float))
        return web.json_response({"output": [value]})

    @route
    async def stats(request):
        s = served.stats
        return web.json_response({"requests": s.requests, "batches": s.batches,
                                  "refused": s.refused, "largest_batch": s.largest_batch,
                                  "pending": served.queue.qsize()})

    async def start_batcher(app):
        served.queue = asyncio.Queue(maxsize=MAX_PENDING)
        app["batcher"] = asyncio.create_task(served.batcher())

    async def stop_batcher(app):
        app["batcher"].cancel()

    app = web.Application(client_max_size=MAX_BODY)
    app.router.add_get("/Info", info)
    app.router.add_get("/Stats", stats)  # not UM-Bridge: the server's counters
    for path, handler in (("/ModelInfo", model_info), ("/InputSizes", input_sizes),
                          ("/OutputSizes", output_sizes), ("/Evaluate", evaluate),
                          ("/Gradient", gradient), ("/ApplyJacobian", apply_jacobian)):
        app.router.add_post(path, handler)
    app.on_startup.append(start_batcher)
    app.on_cleanup.append(stop_batcher)
    return app


def serve(config: CampaignConfig, *, host: str = "127.0.0.1", port: int = 4242,
          client: object | None = None, ready=None) -> None:
    """Serve until SIGTERM or SIGINT; ``ready(url)`` is called once listening (the
    command prints the address: with ``port=0`` the system picks it)."""
    from aiohttp import web

    if not 0 <= port <= 65535:
        raise InputError(f"--port: expected 0 to 65535, got {port}")
    if host not in LOOPBACK:
        print(f"lvstab: warning: serving on {host}: UM-Bridge has no authentication, "
              f"anyone who reaches this address can run the model", file=sys.stderr)
    served = Served(config, client=client)

    async def main() -> None:
        runner = web.AppRunner(make_app(served), handle_signals=False)
        await runner.setup()
        site = web.TCPSite(runner, host, port)
        try:
            await site.start()
        except OSError as exc:
            await runner.cleanup()
            raise InputError(f"--port: cannot listen on {host}:{port} ({exc.strerror})") from None
        bound = runner.addresses[0][1]
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, stop.set)
        if ready is not None:
            ready(f"http://{host}:{bound}")
        await stop.wait()
        await runner.cleanup()

    asyncio.run(main())
