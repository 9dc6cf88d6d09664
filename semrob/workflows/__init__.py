"""Workflows: the jobs a user runs, composed from the parts' seams (the CLI and server call these)."""
