"""`python -m emulator`: the same as `fap-emulator`."""

import sys

from .cli import main

sys.exit(main())
