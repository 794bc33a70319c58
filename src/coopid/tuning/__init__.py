"""Gain tuning: the paper's hybrid evolutionary algorithm, the fitness of eq. 14, batched rollouts."""
