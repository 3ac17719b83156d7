import sys

from mlncla.cli import main

sys.exit(main())
