"""Classical baseline controllers (policy protocol shared with RL agents)."""
