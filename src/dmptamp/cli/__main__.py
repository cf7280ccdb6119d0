import sys

from dmptamp.cli import main

sys.exit(main())
