"""``python -m voabench``: the ``voabench`` command line."""

from voabench.cli import console

console()
