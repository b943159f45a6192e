import sys

from swarmjax.cli import main

sys.exit(main())
