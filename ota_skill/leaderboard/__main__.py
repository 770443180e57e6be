"""`python -m ota_skill.leaderboard` (`cli.main`)."""
import sys

from ota_skill.leaderboard.cli import main

sys.exit(main())
