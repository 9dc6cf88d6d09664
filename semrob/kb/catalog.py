"""OASIS XML catalogs (the ``catalog-v001.xml`` Protégé writes) mapping IRIs to local files.

semrob never fetches an ontology from the network: an ``owl:imports`` IRI must resolve through a
catalog (``uri`` and ``rewriteURI`` entries, ``group`` bases, ``nextCatalog`` chains) or be a
``file:`` IRI or a relative path.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urljoin, urlparse

from semrob.errors import ParseError

_NS = "{urn:oasis:names:tc:entity:xmlns:xml:catalog}"
_XML_BASE = "{http://www.w3.org/XML/1998/namespace}base"


@dataclass
class Catalog:
    """IRI → file mappings read from one or more catalog files."""

    exact: dict[str, str] = field(default_factory=dict)
    rewrites: list[tuple[str, str]] = field(default_factory=list)
    sources: list[Path] = field(default_factory=list)

    @classmethod
    def from_file(cls, path: Path | str) -> "Catalog":
        """Read a catalog file and every catalog it chains to."""
        catalog = cls()
        catalog._read(Path(path), seen=set())
        return catalog

    def merge(self, other: "Catalog") -> "Catalog":
        """A catalog holding both sets of entries (``self`` wins on conflicts)."""
        merged = Catalog(dict(other.exact), list(other.rewrites), other.sources + self.sources)
        merged.exact.update(self.exact)
        merged.rewrites = self.rewrites + merged.rewrites
        return merged

    def _read(self, path: Path, seen: set[Path]) -> None:
        path = path.resolve()
        if path in seen:
            return
        seen.add(path)
        if path.is_dir():
            raise ParseError("the catalog is a folder; name its file (catalog-v001.xml)",
                             where=str(path))
        if not path.is_file():
            raise ParseError("catalog file not found", where=str(path))
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError as exc:
            raise ParseError(f"malformed catalog: {exc}", where=str(path)) from exc
        if root.tag not in (f"{_NS}catalog", "catalog"):
            raise ParseError(f"not an OASIS XML catalog (root element {root.tag})", where=str(path))
        self.sources.append(path)
        self._walk(root, path.parent.as_uri() + "/", path, seen)

    def _walk(self, element: ET.Element, base: str, path: Path, seen: set[Path]) -> None:
        for child in element:
            tag = child.tag.replace(_NS, "")
            child_base = urljoin(base, child.get(_XML_BASE)) if child.get(_XML_BASE) else base
            if tag == "uri" and child.get("name") and child.get("uri"):
                self.exact.setdefault(child.get("name"), urljoin(child_base, child.get("uri")))
            elif tag == "rewriteURI" and child.get("uriStartString"):
                self.rewrites.append((child.get("uriStartString"),
                                      urljoin(child_base, child.get("rewritePrefix", ""))))
            elif tag == "nextCatalog" and child.get("catalog"):
                nxt = _file_from_uri(urljoin(child_base, child.get("catalog")))
                if nxt is not None:
                    self._read(nxt, seen)
            elif tag == "group":
                self._walk(child, child_base, path, seen)

    def resolve(self, iri: str) -> str | None:
        """The mapped URI for ``iri`` (exact entries first, then the longest rewrite), or None."""
        if iri in self.exact:
            return self.exact[iri]
        best = max((r for r in self.rewrites if iri.startswith(r[0])), key=lambda r: len(r[0]),
                   default=None)
        if best is not None:
            return best[1] + iri[len(best[0]):]
        return None


def _file_from_uri(uri: str) -> Path | None:
    parsed = urlparse(uri)
    if parsed.scheme == "file":
        return Path(unquote(parsed.path))
    if parsed.scheme == "":
        return Path(uri)
    return None


def local_file(iri: str, catalog: Catalog | None, relative_to: Path | None) -> Path | None:
    """The local file an import IRI denotes, or None when nothing local is known for it."""
    mapped = catalog.resolve(iri) if catalog is not None else None
    if mapped is not None:
        return _file_from_uri(mapped)
    parsed = urlparse(iri)
    if parsed.scheme == "file":
        return Path(unquote(parsed.path))
    if parsed.scheme == "" and relative_to is not None:
        return (relative_to.parent / iri).resolve()
    return None
