"""The ``apprentice`` command: serve the studio, generate data, run experiments.

Every command has ``--help``. Long work shows a progress bar on stderr; results are written as
JSON and PNG files.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from core.errors import ApprenticeError

if TYPE_CHECKING:
    from core.experiments.registry import LoadedExperiment

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``apprentice`` with all its subcommands."""
    parser = argparse.ArgumentParser(
        prog="apprentice", description="Apprentice: a teaching studio for robots.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_serve(sub)
    _add_generate(sub)
    _add_experiment(sub)
    return parser


def _add_serve(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="serve the REST API and the studio",
                       description="Serve the REST API (with /docs) and the viser studio.")
    p.add_argument("--host", default=None, help="interface to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="REST API port (default 8000)")
    p.add_argument("--studio-port", type=int, default=None, help="studio port (default 8080)")
    p.add_argument("--data", type=Path, default=None, help="data folder (default ./data)")
    p.add_argument("--recordings", type=Path, default=None,
                   help="embedded data set folder (default <repo>/recordings)")
    p.add_argument("--executor", choices=("local", "ray"), default=None,
                   help="where learning runs execute (default: local process pool)")
    p.add_argument("--ray-address", default=None, help="Ray cluster address (auto|HOST:PORT)")
    p.add_argument("--no-build-data", action="store_true",
                   help="do not build the embedded demonstration data on first start")
    p.set_defaults(func=_serve)


def _add_generate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("generate", help="generate demonstration data",
                       description="Generate demonstration data sets.")
    gsub = p.add_subparsers(dest="dataset", required=True, metavar="DATASET")
    k = gsub.add_parser("kitchen", help="the MuJoCo kitchen recordings (RGB-D + hand path)",
                        description="Render the kitchen demonstrations (deterministic, cached).")
    k.add_argument("--out", type=Path, default=None, help="output folder (default recordings/)")
    k.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    k.add_argument("--quick", action="store_true", help="a small subset, fast")
    k.add_argument("--tasks", default=None,
                   help="comma-separated tasks to build (default: all five)")
    k.add_argument("--count", type=int, default=None,
                   help="demonstrations per task (default: the thesis's counts)")
    k.set_defaults(func=_generate_kitchen)


def _add_experiment(sub: argparse._SubParsersAction) -> None:
    from core.experiments.registry import EXPERIMENTS

    p = sub.add_parser("experiment", help="run a learning experiment",
                       description="Run one of the thesis's experiments; writes JSON + PNG.")
    esub = p.add_subparsers(dest="experiment", required=True, metavar="EXPERIMENT")
    for spec in EXPERIMENTS.values():
        e = esub.add_parser(spec.name, help=spec.summary, description=spec.summary)
        e.add_argument("--out", type=Path, default=Path("out") / spec.name,
                       help="output folder for result.json and the plots")
        e.add_argument("--set", dest="overrides", action="append", default=[],
                       metavar="FIELD=VALUE",
                       help="set a config field, nested ones by dotted path (ilc.eta=0.1); "
                            "repeatable; --show-config lists them with their bounds")
        e.add_argument("--seed", type=int, default=None, help="random seed")
        e.add_argument("--executor", choices=("local", "ray"), default="local",
                       help="run learning series locally or as Ray tasks")
        e.add_argument("--ray-address", default=None,
                       help="Ray cluster address (auto|HOST:PORT; default: start a local one)")
        e.add_argument("--show-config", action="store_true",
                       help="print the config fields and their defaults, then exit")
        e.set_defaults(func=_experiment)


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from server.app import create_app
    from server.config import Settings

    settings = Settings.from_env(
        host=args.host, port=args.port, studio_port=args.studio_port, data_dir=args.data,
        recordings_dir=args.recordings, executor=args.executor, ray_address=args.ray_address,
        build_data=not args.no_build_data,
    )
    app = create_app(settings)
    print(f"Apprentice: API http://{settings.host}:{settings.port} (docs at /docs)", flush=True)
    # uvicorn shuts down gracefully on SIGTERM, then re-raises the signal once its own handler
    # is removed. A SIGTERM is how services are stopped, so it ends in exit code 0 here.
    signal.signal(signal.SIGTERM, lambda *_: None)
    uvicorn.run(app, host=settings.host, port=settings.port, workers=1, log_level="info")
    return 0


def _generate_kitchen(args: argparse.Namespace) -> int:
    from core.sim.kitchen_dataset import generate_kitchen

    out = args.out or Path(__file__).resolve().parent.parent / "recordings"
    with _ProgressBar("kitchen") as bar:
        extra = {} if args.tasks is None else {"tasks": tuple(args.tasks.split(","))}
        paths = generate_kitchen(out, seed=args.seed, quick=args.quick, on_progress=bar,
                                 count=args.count, **extra)
    print(f"{len(paths)} recordings in {out}")
    return 0


def _experiment(args: argparse.Namespace) -> int:
    from core.config import flat_fields
    from core.experiments.registry import load_experiment, make_config

    exp = load_experiment(args.experiment)
    if args.show_config:
        for f in flat_fields(exp.config_type):
            kind = f"tuple[{f.item}]" if f.kind == "tuple" else f.kind
            print(f"{f.path:34s} {f.default!r:>22}  {kind:12s} {f.bounds.describe()}")
        return 0
    values = dict(_parse_override(o) for o in args.overrides)
    if args.seed is not None:
        values["seed"] = args.seed
    config = make_config(exp.config_type, values)
    with _ProgressBar(args.experiment) as bar, _series_map(exp, args) as extra:
        result = exp.run(config, on_progress=bar, **extra)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "result.json").write_text(json.dumps(result.to_dict(), indent=2))
    plots = exp.plot(result, args.out)
    print(f"result: {args.out / 'result.json'}")
    for path in plots:
        print(f"plot:   {path}")
    return 0


@contextlib.contextmanager
def _series_map(exp: LoadedExperiment, args: argparse.Namespace) -> Iterator[dict[str, Any]]:
    """The ``map_series`` argument for ``--executor`` (none for local), Ray connected meanwhile.

    Raises:
        ApprenticeError: ``--executor ray`` for an experiment without learning series to fan
            out, or ``--ray-address`` without ``--executor ray``.
    """
    if args.executor == "local":
        if args.ray_address is not None:
            raise ApprenticeError("--ray-address needs --executor ray")
        yield {}
        return
    if not exp.maps_series:
        raise ApprenticeError(
            f"experiment {exp.spec.name!r} has no learning series to fan out; --executor ray "
            "applies to via-point and liquid (or serve it: `apprentice serve --executor ray`)")
    from server.runs.ray_backend import check_address, connect, ray_map

    owns = connect(check_address(args.ray_address))
    try:
        yield {"map_series": ray_map}
    finally:
        if owns:
            import ray

            ray.shutdown()


def _parse_override(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise ApprenticeError(f"--set {text!r}: use FIELD=VALUE")
    key, value = text.split("=", 1)
    return key.strip(), value.strip()


class _ProgressBar:
    """An ``on_progress(step, metrics)`` callback that draws a tqdm bar on stderr."""

    def __init__(self, label: str) -> None:
        from tqdm import tqdm

        self._bar = tqdm(desc=label, unit="step", file=sys.stderr, dynamic_ncols=True)

    def __call__(self, step: int, metrics: dict[str, float]) -> None:
        total = metrics.get("total")
        if total is not None and self._bar.total != total:
            self._bar.total = int(total)
        self._bar.n = int(metrics.get("done", step))
        shown = {k: v for k, v in metrics.items() if k not in ("done", "total")}
        self._bar.set_postfix({k: _short(v) for k, v in list(shown.items())[:4]}, refresh=True)

    def __enter__(self) -> _ProgressBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self._bar.close()


def _short(value: object) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``apprentice`` command (``server/__init__`` has set MUJOCO_GL)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except ApprenticeError as exc:
        print(f"apprentice: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
