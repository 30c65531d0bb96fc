"""`python -m dirax.cli ...`: the same command line as the `dirax` script."""

import sys

from dirax.cli.main import main

sys.exit(main())
