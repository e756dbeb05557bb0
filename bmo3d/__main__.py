import sys

from bmo3d.cli.app import main

sys.exit(main())
