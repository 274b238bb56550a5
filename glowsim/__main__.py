import sys

from glowsim.cli import main

sys.exit(main())
