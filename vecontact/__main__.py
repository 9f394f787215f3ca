"""``python -m vecontact`` is the ``vecontact`` command."""

import sys

from vecontact.cli import main

sys.exit(main())
