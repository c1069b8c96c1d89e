"""``python -m figop_opt.cli``: the ``figop`` command."""

import sys

from figop_opt.cli.entry import main

sys.exit(main())
