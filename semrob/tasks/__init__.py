"""The task store: learned activity sequences as named tasks in the knowledge base."""
