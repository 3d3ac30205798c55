"""Populations: K members (seeds, settings) trained together in one process as one batched computation."""
