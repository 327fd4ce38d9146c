"""``kitpipe view``: the Kitting Viewer in the browser, on the evaluator's simulation.

``--commands`` once: one program, as NIST's viewer shows it. Once per robot (``[ROBOT=]FILE``,
as ``kitpipe evaluate`` takes them): the robots' programs together on one timeline, every
robot drawn and the robot of each command moving."""

from __future__ import annotations

import argparse

from kitpipe.cli.common import (
    add_evaluation_arguments,
    integer,
    load_view_playback,
    print_json,
    real,
)


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``kitpipe view``."""
    add_evaluation_arguments(parser, several=True)
    parser.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)"
    )
    parser.add_argument(
        "--port",
        type=integer,
        default=8080,
        help="port to listen on (default 8080; 0: any free port)",
    )
    parser.add_argument(
        "--speed",
        type=real,
        default=1.0,
        metavar="X",
        help="animation speed: 1 moves the robot at the commanded speed (default 1)",
    )
    parser.add_argument(
        "--dump-dir",
        default=".",
        metavar="DIR",
        help="where the d and t keys save kittingViewer_NNNN.ppm/.txt (default: here)",
    )
    parser.add_argument(
        "--json", action="store_true", help='print {"url": ...} as JSON once the viewer listens'
    )


def run(args: argparse.Namespace) -> int:
    """Serve the viewer until interrupted (Ctrl-C)."""
    import sys

    from kitpipe.errors import UsageError
    from kitpipe.viewer.playback import JointPlayback
    from kitpipe.viewer.web import KittingViewer, serve

    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port must be between 0 and 65535 (got {args.port})")
    if args.speed <= 0:
        raise UsageError(f"--speed must be positive (got {args.speed})")
    playback = load_view_playback(args)

    def announce(viewer: KittingViewer) -> None:
        if args.json:
            info: dict[str, object] = {"url": viewer.url, "commands": playback.count}
            if isinstance(playback, JointPlayback):
                info["robots"] = list(playback.robots)
            print_json(info)
        else:
            print(f"Kitting Viewer: {viewer.url}  (g: next command, Ctrl-C: stop)")
        sys.stdout.flush()

    serve(
        playback,
        host=args.host,
        port=args.port,
        speed=args.speed,
        dump_dir=args.dump_dir,
        on_ready=announce,
    )
    return 0
