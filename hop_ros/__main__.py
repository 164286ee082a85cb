import sys

from hop_ros.cli import main

sys.exit(main())
