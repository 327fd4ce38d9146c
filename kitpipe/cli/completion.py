"""``kitpipe completion SHELL``: the shell completion script of the whole command line.

eval "$(kitpipe completion bash)"          # this shell
kitpipe completion bash > /etc/bash_completion.d/kitpipe
kitpipe completion zsh > ~/.zfunc/_kitpipe
"""

from __future__ import annotations

import argparse

from kitpipe.cli.common import EXIT_OK

SHELLS = ("bash", "zsh", "tcsh")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("shell", choices=SHELLS, help="the shell to complete in")


def run(args: argparse.Namespace) -> int:
    import shtab

    from kitpipe.cli import build_parser

    print(shtab.complete(build_parser(), shell=args.shell), end="")
    return EXIT_OK
