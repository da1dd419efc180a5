"""``sph-slm``: the command line of CONTRACT.md.

Exit codes: 0 done; 2 bad input (one line on stderr, nothing written); 3 the simulation failed;
1 anything else.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys

__all__ = ["main", "build_parser"]

EXIT_OK, EXIT_OTHER, EXIT_INPUT, EXIT_FAILED = 0, 1, 2, 3


class _InputError(Exception):
    pass


class _RunError(Exception):
    """Something failed after the run began (not bad input): exit 1."""


class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line, so that bad input never prints a usage block."""

    def error(self, message):
        raise _InputError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="sph-slm", description="SPH simulation of selective laser melting")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("list", help="list the built-in scenarios and their presets")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("run", help="run a scenario into a run folder")
    p.add_argument("target", metavar="NAME|FILE.toml", help="built-in scenario name or a TOML file")
    p.add_argument("--out", help="run folder (default runs/NAME-PRESET)")
    p.add_argument("--device", help="cpu, cuda or cuda:N (default: cuda where present, else cpu)")
    p.add_argument("--preset", help="a preset of the scenario (quick, seed, ...)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a dotted key of the scenario's TOML (repeatable)")
    p.add_argument("--resume", action="store_true", help="continue from the folder's checkpoint.h5")
    p.add_argument("--force", action="store_true", help="replace an existing run folder")
    p.add_argument("--quiet", action="store_true", help="no progress bar, warnings only")
    p.set_defaults(func=_cmd_run)

    from powder.cli import add_parser as add_powder_parser

    add_powder_parser(sub)
    return parser


def _cmd_list(args) -> int:
    from .base import REGISTRY
    from .config import load_toml

    for name, scenario in sorted(REGISTRY.items()):
        presets = ", ".join(sorted(load_toml(scenario.default_config).get("presets", {})))
        print(f"{name:16s} {scenario.description}")
        print(f"{'':16s} presets: {presets}")
    return EXIT_OK


def _cmd_run(args) -> int:
    from .config import parse_assignment
    from .runner import RunRequest, execute_run, prepare_run

    request = RunRequest(
        args.target, out=args.out, device=args.device, preset=args.preset,
        sets=[parse_assignment(s) for s in args.sets], resume=args.resume, force=args.force,
    )
    sim = prepare_run(request)
    try:
        summary = execute_run(request, sim, quiet=args.quiet)
    except (ValueError, OSError) as e:
        raise _RunError(_one_line(e)) from e
    if not args.quiet:
        keys = [k for k in summary if k not in ("scenario", "preset", "device")]
        for k in keys:
            print(f"{k}: {summary[k]}")
        print(f"run folder: {request.out}")
    return EXIT_OK


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    quiet = "--quiet" in argv
    logging.basicConfig(level=logging.WARNING if quiet else logging.INFO, format="%(message)s")
    from .runner import SimulationFailed

    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        return args.func(args)
    except _InputError as e:
        print(str(e), file=sys.stderr)
        return EXIT_INPUT
    except _RunError as e:
        print(f"sph-slm: {e}", file=sys.stderr)
        return EXIT_OTHER
    except SimulationFailed as e:
        print(f"sph-slm: simulation failed: {e}", file=sys.stderr)
        return EXIT_FAILED
    except (ValueError, OSError) as e:
        print(f"sph-slm: {_one_line(e)}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("sph-slm: interrupted", file=sys.stderr)
        return EXIT_OTHER
    except Exception as e:  # a bug, not bad input: one line, the traceback only on request
        if os.environ.get("SPH_SLM_DEBUG"):
            raise
        print(f"sph-slm: internal error: {type(e).__name__}: {_one_line(e)} (set SPH_SLM_DEBUG=1 for the "
              "traceback)", file=sys.stderr)
        return EXIT_OTHER


def _one_line(e: Exception) -> str:
    text = str(e) if str(e) else type(e).__name__
    if isinstance(e, OSError) and e.filename:
        text = f"{e.filename}: {e.strerror or text}"
    return " ".join(text.split())
