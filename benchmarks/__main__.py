"""``python -m benchmarks --out DIR``: see :mod:`benchmarks.bench`."""

import sys

from benchmarks.bench import main

sys.exit(main())
