"""The main job (``python -m train.leaderboard``): every policy of the registry on the suite, ranked per track."""
