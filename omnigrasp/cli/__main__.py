import sys

from omnigrasp.cli import main

sys.exit(main())
