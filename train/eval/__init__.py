"""Fly policies over batched episodes and score them: the runner, the scoring rule, the record store."""
