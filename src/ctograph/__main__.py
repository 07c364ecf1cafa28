import sys

from ctograph.cli import main

sys.exit(main())
