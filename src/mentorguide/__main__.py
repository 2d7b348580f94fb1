"""``python -m mentorguide``: the same as the ``mentorguide`` command."""

import sys

from mentorguide.cli import main

sys.exit(main())
