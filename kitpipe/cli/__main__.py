"""``python -m kitpipe.cli``: the ``kitpipe`` command, as ``python -m kitpipe`` is."""

from kitpipe.cli import entry

if __name__ == "__main__":
    entry()
