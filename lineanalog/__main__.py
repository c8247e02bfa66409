import sys

from lineanalog.cli import main

sys.exit(main())
