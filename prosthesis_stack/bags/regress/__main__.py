"""``python -m prosthesis_stack.bags.regress``: the same as ``prosthesis regress``."""

import sys

from prosthesis_stack.bags.regress.cli import main

sys.exit(main())
