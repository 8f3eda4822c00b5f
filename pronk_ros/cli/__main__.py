"""`python -m pronk_ros.cli` is the `pronk` command."""

import sys

from pronk_ros.cli import main

sys.exit(main())
