"""``python -m voabench``: the ``voabench`` command line."""

import sys

from voabench.cli import main

sys.exit(main())
