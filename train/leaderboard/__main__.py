"""``python -m train.leaderboard``: the main job."""

from train.leaderboard.main import main

main()
