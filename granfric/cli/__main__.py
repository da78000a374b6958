"""``python -m granfric.cli``: the same as the ``granfric`` command."""
import sys

from granfric.cli import main

sys.exit(main())
