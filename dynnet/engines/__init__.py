"""Engines: who computes a round's per-node and per-edge steps (the scheduler runs the rounds)."""
