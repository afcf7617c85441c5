"""`python -m warptex ...` = the `warptex` command."""
import sys

from .cli import main

sys.exit(main())
