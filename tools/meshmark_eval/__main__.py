"""Runs the evaluation: `python tools/meshmark_eval ...` from the repository,
or `python -m meshmark_eval ...` with tools/ on PYTHONPATH."""
import os
import sys

if not __package__:
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from meshmark_eval.run import main  # noqa: E402

sys.exit(main())
