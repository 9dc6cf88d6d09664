"""Perception: sensors in, per-hand symbolic states out."""
