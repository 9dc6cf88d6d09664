"""Inference: recognising activities from states, batch and online, with explanations."""
