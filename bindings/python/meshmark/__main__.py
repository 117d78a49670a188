"""python -m meshmark: the same as the `meshmark` command."""

import sys

from .cli import main

sys.exit(main())
