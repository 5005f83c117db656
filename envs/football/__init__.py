"""Google Research Football scenarios as PettingZoo parallel environments."""
