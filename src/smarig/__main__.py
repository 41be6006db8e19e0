import sys

from smarig.cli import main

sys.exit(main())
