"""Exporters: free functions from learned models and results to Prolog text and RDF."""
