import sys

from bmo3d.cli import main

sys.exit(main())
