"""The ``spinweb`` command (docs/api.md, "Command line").

::

    spinweb simulate REQ.json [-o OUT.json] [--csv OUT.csv]
    spinweb budgets REQ.json [-o OUT.json]
    spinweb flywheel REQ.json [-o OUT.json]
    spinweb sizing REQ.json [-o OUT.json] [--csv OUT.csv]
    spinweb mission REQ.json [-o OUT.json] [--csv OUT.csv]
    spinweb fe REQ.json [-o OUT.json] [--csv OUT.csv] [--estimate]
    spinweb serve [--host 127.0.0.1] [--port 8000] [--workers N]
    spinweb worker [--threads 1]
    spinweb --version

``REQ.json`` is the body of the matching REST request (``-`` reads stdin); it goes through the
same schemas and checks as the API, with the same defaults (the arm model is "lagrange" unless
the request names "paper"). The result JSON goes to ``-o FILE`` (stdout by default).

Exit codes: 0 success; 1 the simulation did not reach ``t_end`` (the result is still written)
or an unexpected error; 2 bad usage or bad input, one ``field.path: rule`` line per error on
stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from spinweb import __version__

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


class _InputError(Exception):
    """Bad input for the CLI: lines to print on stderr."""

    def __init__(self, lines: Sequence[str]) -> None:
        super().__init__("\n".join(lines))
        self.lines = list(lines)


def _read_json(path: str) -> Any:
    try:
        text = sys.stdin.read() if path == "-" else Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise _InputError([f"{path}: cannot read: {exc.strerror or exc}"]) from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise _InputError(
            [f"{path}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"]
        ) from None


def _write(path: str | None, text: str) -> None:
    if path is None or path == "-":
        sys.stdout.write(text)
        if not text.endswith("\n"):
            sys.stdout.write("\n")
        sys.stdout.flush()
        return
    Path(path).write_text(text if text.endswith("\n") else text + "\n", encoding="utf-8")


def _parse(model: Any, path: str) -> Any:
    from spinweb.schemas import parse

    with _reported():
        return parse(model, _read_json(path))


class _reported:
    """Bad input (:class:`~spinweb.schemas.errors.RequestInvalid`) as ``field.path: rule``
    lines on stderr and exit code 2."""

    def __enter__(self) -> None:
        return None

    def __exit__(self, typ: Any, exc: Any, tb: Any) -> bool:
        from spinweb.schemas.errors import RequestInvalid, format_error

        if isinstance(exc, RequestInvalid):
            raise _InputError([format_error(e) for e in exc.errors]) from None
        return False


def _write_result(args: argparse.Namespace, result: Any, indent: bool = False) -> None:
    """The result's JSON to ``-o`` (or stdout), its CSV to ``--csv`` (where the command has
    one)."""
    from spinweb.service import dumps_str

    _write(args.output, dumps_str(result.to_data(), indent=indent))
    if getattr(args, "csv", None):
        _write(args.csv, result.to_csv())


def _failed(what: str, result: Any) -> int:
    """Exit code of a result: 0 succeeded, else 1 with its status and message on stderr."""
    if result.success:
        return EXIT_OK
    verb = "was cancelled" if result.status == "cancelled" else f"failed ({result.status})"
    print(f"error: {what} {verb}: {result.message}", file=sys.stderr)
    return EXIT_FAILED


def _cmd_simulate(args: argparse.Namespace) -> int:
    from spinweb import service
    from spinweb.schemas import SimulateRequest
    from spinweb.settings import get_settings

    req = _parse(SimulateRequest, args.request)
    settings = get_settings()
    with _reported():
        result = service.simulate(
            req,
            max_samples=settings.max_samples,
            max_t_end=settings.max_t_end,
            max_steps=settings.max_steps,
        )
    _write_result(args, result)
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    print(_summary_line("simulate", result.summary, args), file=sys.stderr)
    return _failed("the integration", result)


def _num(v: Any, unit: str) -> str:
    return "-" if v is None else f"{v:.4g} {unit}"


def _summary_line(command: str, summary: dict[str, Any], args: argparse.Namespace) -> str:
    """``simulate: t_1 = 55.03 s, omega_h,min = 0.02906 rad/s; wrote out/a.json``."""
    t1 = summary.get("t_deployed")
    parts = [
        f"t_1 = {_num(t1, 's') if t1 is not None else 'never (not deployed)'}",
        f"omega_h,min = {_num(summary.get('omega_hub_min'), 'rad/s')}",
    ]
    if "deployed" in summary:  # the FE verdict
        parts.append("deployed" if summary["deployed"] else "not deployed")
    files = [f for f in (args.output, getattr(args, "csv", None)) if f and f != "-"]
    where = f"; wrote {', '.join(files)}" if files else ""
    return f"{command}: {', '.join(parts)}{where}"


def _cmd_small(args: argparse.Namespace) -> int:
    from spinweb import service
    from spinweb.schemas import BudgetsRequest, FlywheelRequest

    model, run = {
        "budgets": (BudgetsRequest, service.budgets),
        "flywheel": (FlywheelRequest, service.flywheel),
    }[args.command]
    req = _parse(model, args.request)
    with _reported():
        result = run(req)
    _write_result(args, result, indent=True)
    return EXIT_OK


def _cmd_grid(args: argparse.Namespace) -> int:
    """``spinweb sizing`` and ``spinweb mission``: any grid size, with a progress bar."""
    from spinweb import service
    from spinweb.progress import ProgressBar
    from spinweb.schemas import MissionRequest, SizingRequest

    model = SizingRequest if args.command == "sizing" else MissionRequest
    run = service.sizing if args.command == "sizing" else service.mission
    req = _parse(model, args.request)
    bar = ProgressBar(f"{args.command} {len(req.omega_max)}x{len(req.hub_radius)}")

    def progress(done: int, total: int) -> None:
        bar.update(done / total, f"{done}/{total} cells")

    try:
        with _reported():
            result = run(req, workers=args.workers, progress=progress)
    finally:
        bar.close()
    _write_result(args, result, indent=True)
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    return EXIT_OK


def _run_with_bar(label: str, fn: Callable[[Any, Any], Any]) -> Any:
    """``fn(progress, cancel)`` under a progress bar; Ctrl-C sets ``cancel`` and re-raises."""
    import threading

    from spinweb.progress import ProgressBar

    stop = threading.Event()
    bar = ProgressBar(label)
    try:
        return fn(bar.update, stop.is_set)
    except KeyboardInterrupt:  # pragma: no cover - interactive
        stop.set()
        raise
    finally:
        bar.close()


def _cmd_fe(args: argparse.Namespace) -> int:
    """``spinweb fe``: the explicit FE model with a progress bar; Ctrl-C stops it cleanly."""
    from spinweb import service
    from spinweb.schemas import FEEnsembleRequest, FERequest, parse

    data = _read_json(args.request)
    if isinstance(data, dict) and "params" in data and data.get("kind", "fe") == "fe":
        data = data["params"]  # a whole job body
    with _reported():
        req = parse(FERequest, data)
        if args.estimate:
            _write(args.output, service.dumps_str(service.estimate_fe(req), indent=True))
            return EXIT_OK
        if args.ensemble is not None:
            ens = parse(
                FEEnsembleRequest,
                {"fe": data, "members": args.ensemble, "perturbation": args.perturbation},
            )
            return _fe_ensemble(args, ens)
        service.fe_params(req)  # the rules across fields, before the progress bar
    result = _run_with_bar("fe", lambda progress, cancel: service.fe(req, progress, cancel))
    _write_result(args, result)
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    print(_summary_line("fe", result.summary, args), file=sys.stderr)
    return _failed("the FE run", result)


def _fe_ensemble(args: argparse.Namespace, req: Any) -> int:
    """``spinweb fe REQ --ensemble N``: the perturbed ensemble, one line per member."""
    from spinweb import service

    service.fe_params(req.fe, ("fe",))  # bad input before the progress bar

    def go(progress: Any, cancel: Any) -> Any:
        return service.fe_ensemble(req, workers=args.workers, progress=progress, cancel=cancel)

    with _reported():
        result = _run_with_bar("fe ensemble", go)
    _write_result(args, result)
    for m in result.members:
        s = m["summary"]
        taut = s.get("taut_fraction_final")
        radius = s.get("corner_radius_final")
        balance = s.get("energy_balance_max")
        print(
            f"member {m['member']}: {m['status']}, omega_0 {m['omega_0']:.12g} rad/s, "
            f"taut {'-' if taut is None else f'{taut:.3f}'}, corner radius "
            f"{'-' if radius is None else f'{radius:.4g}'} m, deployed {s.get('deployed')}, "
            f"wound back {s.get('nodes_wound_back')}, energy balance "
            f"{'-' if balance is None else f'{balance:.2%}'}",
            file=sys.stderr,
        )
        for warning in m.get("warnings", []):
            if warning.startswith("numerical error"):
                print(f"warning: member {m['member']}: {warning}", file=sys.stderr)
    share = result.fractions.get("deployed")
    if share is not None:
        print(f"deployed in {share:.0%} of the members that ran", file=sys.stderr)
    return _failed("the ensemble", result)


class _Stopped(Exception):
    """SIGTERM reached ``spinweb serve`` (after uvicorn's graceful shutdown)."""


def _raise_stopped(signum: int, frame: Any) -> None:
    raise _Stopped()


def _cmd_serve(args: argparse.Namespace) -> int:
    """API + frontend (uvicorn) and ``SPINWEB_WORKERS`` local ``spinweb worker`` processes,
    each restarted when it dies; SIGINT or SIGTERM stops all (running jobs are re-queued)."""
    import signal

    import uvicorn

    from spinweb.jobs.db import JobStore
    from spinweb.jobs.worker import WorkerPool
    from spinweb.settings import get_settings

    settings = get_settings()
    assert settings.database_url
    store = JobStore(settings.database_url)
    try:
        store.create_tables()  # once, before the API and the workers race for it
    except Exception as exc:  # a database still starting: the API answers 503 meanwhile
        print(f"warning: the job database is not available yet: {exc}", file=sys.stderr)
    finally:
        store.dispose()
    n = settings.workers if args.workers is None else args.workers
    pool = WorkerPool(n) if n > 0 else None
    previous = signal.signal(signal.SIGTERM, _raise_stopped)
    if pool is not None:
        pool.start()
    try:
        uvicorn.run(
            "spinweb.api:app",
            host=args.host or settings.host,
            port=args.port or settings.port,
            log_level=args.log_level,
        )
    except _Stopped:
        pass
    finally:
        if pool is not None:
            pool.stop()
        signal.signal(signal.SIGTERM, previous)
    return EXIT_OK


def _cmd_worker(args: argparse.Namespace) -> int:
    """A worker for the configured queue (Huey consumer, SIGINT: graceful stop)."""
    import logging

    from spinweb.jobs.worker import run_worker
    from spinweb.settings import get_settings

    logging.basicConfig(
        level=getattr(logging, args.log_level.upper()),
        format="%(asctime)s %(levelname)s [%(process)d] %(name)s: %(message)s",
    )
    if args.check:
        from spinweb.jobs.worker import check

        ok, message = check(get_settings())
        print(message, file=sys.stdout if ok else sys.stderr)
        return EXIT_OK if ok else EXIT_FAILED
    return run_worker(get_settings(), threads=args.threads)


def _request_command(
    sub: Any, name: str, func: Any, help_: str, description: str, csv: str | None = None
) -> argparse.ArgumentParser:
    """A subcommand that reads REQ.json and writes the result JSON (and optionally CSV)."""
    p: argparse.ArgumentParser = sub.add_parser(name, help=help_, description=description)
    p.add_argument("request", metavar="REQ.json", help="request file ('-' reads stdin)")
    p.add_argument("-o", "--output", metavar="OUT.json", help="result JSON (default stdout)")
    if csv is not None:
        p.add_argument("--csv", metavar="OUT.csv", help=csv)
    p.set_defaults(func=func)
    return p


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``spinweb``."""
    parser = argparse.ArgumentParser(
        prog="spinweb",
        description="Spin deployment of square space webs: the analytical arm model, "
        "deployment budgets, flywheel sizing, the Fig. 14 torque and power search, mission "
        "sizing, the 3D finite-element model, and the REST API with its page and job workers.",
        epilog="REQ.json is the body of the matching REST request (docs/api.md); "
        "'spinweb COMMAND --help' for a command's options.",
    )
    parser.add_argument("--version", action="version", version=f"spinweb {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    _request_command(
        sub,
        "simulate",
        _cmd_simulate,
        "analytical 3-DOF arm model, one run",
        "Run the analytical 3-DOF model on REQ (the body of POST /api/v1/analytical/simulate; "
        "'-' for stdin); the arm model is system.arm_model, 'lagrange' unless REQ names "
        "'paper'. A one-line summary goes to stderr.",
        csv="also write the time series as CSV",
    )
    for name, help_, body in (
        ("budgets", "momentum and energy budgets of a free deployment", "POST /api/v1/budgets"),
        ("flywheel", "size the counter-rotating flywheel disc", "POST /api/v1/flywheel"),
    ):
        _request_command(sub, name, _cmd_small, help_, f"{help_.capitalize()} (body of {body}).")
    for name, help_, body in (
        (
            "sizing",
            "least torque and power over a grid (Fig. 14)",
            "POST /api/v1/sizing/torque-power, any grid size",
        ),
        (
            "mission",
            "designs that meet a mission's limits",
            "POST /api/v1/sizing/mission, any grid size",
        ),
    ):
        p = _request_command(
            sub,
            name,
            _cmd_grid,
            help_,
            f"{help_.capitalize()} (body of {body}).",
            csv="also write one row per cell as CSV",
        )
        p.add_argument("--workers", type=int, default=None, help="threads (default: cores)")
    p = _request_command(
        sub,
        "fe",
        _cmd_fe,
        "3D finite-element deployment (an fe job's params)",
        "Run the explicit FE deployment of REQ (JSON: an fe job's params). A one-line "
        "summary goes to stderr.",
        csv="also write the time series as CSV",
    )
    p.add_argument(
        "--estimate", action="store_true", help="print the size and cost of the run, do not run"
    )
    p.add_argument(
        "--ensemble",
        type=int,
        default=None,
        metavar="N",
        help="run N members with omega_0 perturbed (the spread of a chaotic deployment)",
    )
    p.add_argument(
        "--perturbation",
        type=float,
        default=1e-9,
        help="relative step of omega_0 between ensemble members (default 1e-9)",
    )
    p.add_argument(
        "--workers", type=int, default=None, help="ensemble members at once (default: cores)"
    )

    p = sub.add_parser(
        "serve",
        help="serve the REST API, the page and job workers",
        description="Serve the REST API and the page, with SPINWEB_WORKERS local workers.",
    )
    p.add_argument("--host", default=None, help="bind address (default SPINWEB_HOST, 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="port (default SPINWEB_PORT, 8000)")
    p.add_argument(
        "--log-level",
        default="info",
        choices=["critical", "error", "warning", "info", "debug"],
        help="uvicorn log level (default info)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default SPINWEB_WORKERS, the number of cores; 0: none)",
    )
    p.set_defaults(func=_cmd_serve)

    p = sub.add_parser(
        "worker",
        help="a job worker for the configured queue",
        description="Run jobs from SPINWEB_QUEUE_URL, records in SPINWEB_DATABASE_URL. "
        "SIGINT stops gracefully (running jobs go back to the queue), SIGTERM at once.",
    )
    p.add_argument("--threads", type=int, default=1, help="jobs run at the same time (default 1)")
    p.add_argument(
        "--log-level",
        default="info",
        choices=["critical", "error", "warning", "info", "debug"],
        help="log level (default info)",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="only check that the job database and the queue answer (exit 0), then exit",
    )
    p.set_defaults(func=_cmd_worker)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``spinweb`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except _InputError as exc:
        for line in exc.lines:
            print(f"error: {line}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130
    except Exception as exc:
        print(f"error: unexpected {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
