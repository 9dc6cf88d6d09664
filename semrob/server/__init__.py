"""semrob's HTTP interface: the SPARQL 1.1 Protocol, JSON Prolog queries, tasks and a web page.

It calls the Python API only (DESIGN.md): :mod:`semrob.server.app` maps requests onto a
:class:`~semrob.kb.knowledge_base.KnowledgeBase`, :mod:`semrob.server.prolog_sessions` keeps the
rosprolog-style query sessions, and ``page.html`` is the page served at ``/``.
"""
