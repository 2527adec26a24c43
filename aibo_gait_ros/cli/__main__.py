"""``python -m aibo_gait_ros.cli``: the ``aibo-gait`` command."""
import sys

from aibo_gait_ros.cli import main

sys.exit(main())
