import sys

from hop_ros.suite.cli import main

sys.exit(main())
