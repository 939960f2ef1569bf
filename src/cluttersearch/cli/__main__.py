"""python -m cluttersearch.cli"""

import sys

from . import main

sys.exit(main())
