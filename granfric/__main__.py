"""``python -m granfric``: the same as the ``granfric`` command."""
import sys

from granfric.cli import main

sys.exit(main())
