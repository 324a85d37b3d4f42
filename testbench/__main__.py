"""``python -m testbench`` is the ``testbench`` command."""

import sys

from testbench.cli import main

sys.exit(main())
