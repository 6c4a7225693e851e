"""Mutation fuzzing of the readers: targets, mutators, seeds and the harness (see harness.py)."""
