"""``kitpipe render``: an image of the workstation after command N, without a browser."""

from __future__ import annotations

import argparse

from kitpipe.cli.common import add_evaluation_arguments, integer, load_playback, print_json


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``kitpipe render``."""
    add_evaluation_arguments(parser)
    parser.add_argument(
        "--at",
        type=integer,
        required=True,
        metavar="N",
        help="draw the state after command N (0: the initial state; -1: after the last)",
    )
    parser.add_argument(
        "--out", required=True, metavar="FILE", help="image file: FILE.png or FILE.ppm"
    )
    parser.add_argument("--width", type=integer, default=960, help="image width in pixels")
    parser.add_argument("--height", type=integer, default=600, help="image height in pixels")
    parser.add_argument(
        "--plain",
        action="store_true",
        help="the workstation alone: no labels, no kit view, no score",
    )
    parser.add_argument(
        "--windows",
        action="store_true",
        help="put the text of the Metrics & Settings and Command & Messages windows beside the "
        "scene, as the original's d key saves all three windows",
    )
    parser.add_argument("--json", action="store_true", help="print what was written as JSON")


def run(args: argparse.Namespace) -> int:
    """Render the scene after command N into the file."""
    from kitpipe.errors import UsageError, ViewerError
    from kitpipe.viewer.playback import windows_text
    from kitpipe.viewer.render import Pictures, image_format, render_windows, write_image

    try:
        image_format(args.out)
    except ViewerError as exc:  # the file name says nothing of the format
        raise UsageError(str(exc)) from None
    if not (16 <= args.width <= 8192 and 16 <= args.height <= 8192):
        raise UsageError(f"--width and --height must be 16..8192 (got {args.width}x{args.height})")
    playback = load_playback(args)
    at = playback.count if args.at == -1 else args.at
    if not 0 <= at <= playback.count:
        raise UsageError(
            f"--at {args.at}: the program has {playback.count} commands (use 0..{playback.count}"
            " or -1)"
        )
    # the camera, the kit view's place and the labels' rules are those of report.html
    pictures = Pictures(
        playback.step,
        playback.inputs.goal,
        width=args.width,
        height=args.height,
        labels=not args.plain,
        kit_view=not args.plain,
    )
    step = playback.jump(at)
    last = at == playback.count and not args.plain
    score = playback.evaluation.score if last else None
    picture = pictures.draw(step, score=score)
    image = picture.image
    if args.windows:
        image = render_windows(image, windows_text(step, ()))
    write_image(image, args.out)
    if args.json:
        print_json(
            {
                "out": args.out,
                "at": at,
                "command": step.command.name if step.command else None,
                "width": int(image.shape[1]),
                "height": int(image.shape[0]),
                "labels": [label.text for label in picture.labels],
                "kit_view": pictures.focus.caption
                if pictures.focus is not None and picture.inset is not None
                else None,
                "kit_view_labels": [label.text for label in picture.inset_labels],
                "score": score if picture.score is not None else None,
            }
        )
    else:
        scored = f", score {score:.6f}" if score is not None and picture.score else ""
        print(f"{args.out}: the workstation after command {at} of {playback.count}{scored}")
    return 0
