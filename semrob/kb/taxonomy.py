"""The class taxonomy: the reflexive-transitive closure of rdfs:subClassOf, kept in memory.

DESIGN.md: subsumption is precomputed, never searched. ``owl:equivalentClass`` counts as a
subclass edge both ways, so cycles are allowed and collapse into one set of ancestors. Every
named class is also below ``owl:Thing`` (OWL semantics). Blank-node classes take part only when
they have superclasses of their own (otherwise no path between named classes runs through them),
and never appear in answers.

Two representations serve two kinds of caller: per-class frozensets of ancestor IRIs for the
single ``subsumes`` (one dict lookup and one set probe), and integer arrays for the vectorised
``subsumes_batch`` (a bit matrix while it stays small, sorted packed pair keys beyond).
"""

from __future__ import annotations

import itertools
from collections import defaultdict
from collections.abc import Iterable
from graphlib import TopologicalSorter
from pathlib import Path

import numpy as np
import pyoxigraph as ox

from semrob import vocab
from semrob.kb.store import Store

# A dense bit matrix costs classes² / 8 bytes; beyond this many classes use packed keys.
DENSE_LIMIT = 20_000

_META_NAMESPACES = (vocab.OWL, vocab.RDF, vocab.RDFS)


def _key(term: ox.NamedNode | ox.BlankNode) -> str:
    return term.value if isinstance(term, ox.NamedNode) else "_:" + term.value


def _named(key: str) -> bool:
    return not key.startswith("_:")


def reachable(start, adjacency) -> set:
    """``start`` and every node reached from it along ``adjacency[node]`` (lists or sets)."""
    seen, stack = {start}, [start]
    while stack:
        for nxt in adjacency[stack.pop()]:
            if nxt not in seen:
                seen.add(nxt)
                stack.append(nxt)
    return seen


class Taxonomy:
    """Class closure and instance index computed from a store; refreshed as classes are added."""

    def __init__(self) -> None:
        self.classes_: list[str] = []
        self.index_: dict[str, int] = {}
        # Direct edges as short lists (1.1 entries on average in KnowRob-like ontologies): a
        # list costs a third of a set, which matters at 10^5 classes.
        self._parents: list[list[int]] = []
        self._children: list[list[int]] = []
        self._ancestors: list[frozenset[int]] = []
        self._ancestor_iris: dict[str, frozenset[str]] = {}
        # Class → its direct members. A list (a dict would cost ~15 MB more per 250 k members):
        # a typing asserted twice appears twice, instances() de-duplicates, and removing a
        # typing removes every copy.
        self._instances: dict[int, list[str]] = defaultdict(list)
        # Descendant sets are found by walking child edges on demand (an index of all of them
        # would cost as much memory as the ancestors); the most recent ones are kept.
        self._descendants: dict[int, frozenset[int]] = {}
        self._batch: _BatchIndex | None = None
        self._members: _MemberIndex | None = None
        self._covers: dict[int, int] = {}
        # Counts changes to the closure, so what was compiled from it can tell it is stale;
        # retired_: the knowledge base has dropped it for a rebuilt one.
        self.revision_ = 0
        self.retired_ = False

    # --- building ------------------------------------------------------------------------------
    @classmethod
    def from_store(cls, store: Store) -> "Taxonomy":
        """Read every subclass, equivalence, class declaration and typing in the store."""
        edges, classes, types = read_taxonomy_triples(store)
        tax = cls()
        tax._build(edges, classes, types)
        return tax

    @classmethod
    def from_edges(cls, edges: Iterable[tuple[str, str]], classes: Iterable[str] = (),
                   types: Iterable[tuple[str, str]] = ()) -> "Taxonomy":
        """A taxonomy from (sub, super) IRI pairs, extra class IRIs and (individual, class) pairs."""
        tax = cls()
        tax._build(list(edges), set(classes), list(types))
        return tax

    def _node(self, key: str) -> int:
        idx = self.index_.get(key)
        if idx is None:
            idx = len(self.classes_)
            self.index_[key] = idx
            self.classes_.append(key)
            self._parents.append([])
            self._children.append([])
        return idx

    def _build(self, edges: list[tuple[str, str]], classes: set[str],
               types: list[tuple[str, str]]) -> None:
        with_parents = {s for s, _ in edges}
        for key in sorted(classes | {k for e in edges for k in e}):
            if _named(key) or key in with_parents:
                self._node(key)
        thing = self._node(vocab.OWL_THING)
        for sub, sup in edges:
            if sub in self.index_ and sup in self.index_:
                self._link(self.index_[sub], self.index_[sup])
        for idx, key in enumerate(self.classes_):
            if _named(key) and idx != thing:
                self._link(idx, thing)
        self._close_all()
        for individual, cls in types:
            idx = self.index_.get(cls)
            if idx is not None:
                self._instances[idx].append(individual)
        self._members = None

    def _link(self, sub: int, sup: int) -> None:
        if sub != sup and sup not in self._parents[sub]:
            self._parents[sub].append(sup)
            self._children[sup].append(sub)

    def _close_all(self) -> None:
        components = _strongly_connected(self._parents)
        comp_of = {n: ci for ci, comp in enumerate(components) for n in comp}
        graph = {ci: {comp_of[p] for n in comp for p in self._parents[n]} - {ci}
                 for ci, comp in enumerate(components)}
        comp_anc: dict[int, frozenset[int]] = {}
        for ci in TopologicalSorter(graph).static_order():  # parents before children
            members = frozenset(components[ci])
            comp_anc[ci] = members.union(*(comp_anc[p] for p in graph[ci]))
        self._ancestors = [comp_anc[comp_of[n]] for n in range(len(self.classes_))]
        self._ancestor_iris = {}
        self._invalidate()

    def _invalidate(self) -> None:
        self.revision_ += 1
        self._ancestor_iris.clear()
        self._descendants = {}
        self._covers = {}
        self._batch = None
        self._members = None

    def add_edges(self, edges: Iterable[tuple[str, str]], classes: Iterable[str] = ()) -> None:
        """Add subclass edges (and classes) without recomputing the whole closure."""
        for key in classes:
            if key not in self.index_:
                self._add_class(key)
        for sub, sup in edges:
            a = self.index_.get(sub)
            if a is None:
                a = self._add_class(sub)
            b = self.index_.get(sup)
            if b is None:
                b = self._add_class(sup)
            if a == b or b in self._parents[a]:
                continue
            self._link(a, b)
            if b in self._ancestors[a]:
                continue
            gained = self._ancestors[b]
            for d in reachable(a, self._children):  # everything below a, a included
                self._ancestors[d] = self._ancestors[d] | gained
        self._invalidate()

    def _add_class(self, key: str) -> int:
        thing = self.index_.get(vocab.OWL_THING)
        if thing is None:  # an empty taxonomy: owl:Thing first, so ids and ancestors align
            thing = self._node(vocab.OWL_THING)
            self._ancestors.append(frozenset({thing}))
            if key == vocab.OWL_THING:
                return thing
        idx = self._node(key)
        self._ancestors.append(frozenset({idx}))
        if _named(key) and idx != thing:
            self._link(idx, thing)
            self._ancestors[idx] = frozenset({idx, thing})
        return idx

    def add_instances(self, types: Iterable[tuple[str, str]]) -> None:
        """Record (individual, class) typings."""
        for individual, cls in types:
            idx = self.index_.get(cls)
            if idx is not None:
                self._instances[idx].append(individual)
        self._members = None

    def remove_instances(self, types: Iterable[tuple[str, str]]) -> None:
        """Forget (individual, class) typings no longer asserted anywhere."""
        for individual, cls in types:
            idx = self.index_.get(cls)
            members = self._instances.get(idx) if idx is not None else None
            if members and individual in members:
                members[:] = [m for m in members if m != individual]
                self._members = None

    def add_quads(self, quads: Iterable[ox.Quad]) -> None:
        """Extend the taxonomy with whatever classes, edges and typings the quads add."""
        edges, classes, types = taxonomy_triples(quads)
        # As in a full build: blank-node classes count only with superclasses of their own.
        with_parents = {sub for sub, _ in edges}
        self.add_edges([(a, b) for a, b in edges if _named(b) or b in with_parents], classes)
        self.add_instances(types)

    # --- persisting -----------------------------------------------------------------------------
    def save(self, path: Path, *, tag: str) -> None:
        """Write the taxonomy as plain arrays (no pickle) with a tag saying what it is of."""
        n = len(self.classes_)
        anc_ptr, anc_idx = _csr(self._ancestors)
        par_ptr, par_idx = _csr(self._parents)
        inst = [(ind, c) for c, members in self._instances.items() for ind in members]
        tmp = path.with_name(path.name + ".part.npz")
        np.savez(tmp, format=np.array([CACHE_FORMAT]), tag=np.array([tag]),
                 classes=_blob(self.classes_), n=np.array([n]),
                 anc_ptr=anc_ptr, anc_idx=anc_idx, par_ptr=par_ptr, par_idx=par_idx,
                 inst_names=_blob([i for i, _ in inst]),
                 inst_classes=np.array([c for _, c in inst], dtype=np.int64))
        tmp.replace(path)

    @classmethod
    def load(cls, path: Path, *, tag: str) -> "Taxonomy | None":
        """The taxonomy saved at ``path`` if its tag matches, else None."""
        try:
            data = np.load(path, allow_pickle=False)
        except (OSError, ValueError):
            return None
        with data:
            if str(data["format"][0]) != CACHE_FORMAT or str(data["tag"][0]) != tag:
                return None
            tax = cls()
            tax.classes_ = _unblob(data["classes"])
            tax.index_ = {k: i for i, k in enumerate(tax.classes_)}
            tax._ancestors = _uncsr(data["anc_ptr"], data["anc_idx"], frozenset)
            tax._parents = _uncsr(data["par_ptr"], data["par_idx"], list)
            tax._children = [[] for _ in tax.classes_]
            for sub, parents in enumerate(tax._parents):
                for sup in parents:
                    tax._children[sup].append(sub)
            for name, c in zip(_unblob(data["inst_names"]), data["inst_classes"].tolist()):
                tax._instances[c].append(name)
        return tax

    # --- asking --------------------------------------------------------------------------------
    def __contains__(self, iri: str) -> bool:
        return iri in self.index_

    def __len__(self) -> int:
        return sum(1 for k in self.classes_ if _named(k))

    def subsumes(self, sub: str, sup: str) -> bool:
        """True when ``sub`` ⊑* ``sup`` (reflexive for known classes)."""
        ancestors = self._ancestor_iris.get(sub)
        if ancestors is None:
            ancestors = self._ancestor_set(sub)
            if ancestors is None:
                return False
        return sup in ancestors

    def _ancestor_set(self, iri: str) -> frozenset[str] | None:
        idx = self.index_.get(iri)
        if idx is None:
            return None
        names = frozenset(self.classes_[a] for a in self._ancestors[idx])
        self._ancestor_iris[iri] = names
        return names

    def parents(self, iri: str) -> list[str]:
        """The direct superclasses of a class, in the order the ontology gave them."""
        idx = self.index_.get(iri)
        return [] if idx is None else [self.classes_[p] for p in self._parents[idx]]

    def chain(self, sub: str, sup: str) -> list[str]:
        """A shortest path of direct subclass steps from ``sub`` up to ``sup`` ([] if none),
        through named classes only: an anonymous class on the way (a restriction) is left out,
        and the steps either side of it still hold, by transitivity."""
        start, goal = self.index_.get(sub), self.index_.get(sup)
        if start is None or goal is None or not self.subsumes(sub, sup):
            return []
        previous = {start: -1}
        frontier = [start]
        while frontier and goal not in previous:
            following = []
            for node in frontier:
                for parent in self._parents[node]:
                    if parent not in previous:
                        previous[parent] = node
                        following.append(parent)
            frontier = following
        if goal not in previous:
            return [sub, sup]  # reached through an equivalence, not a chain of steps
        path, node = [], goal
        while node != -1:
            path.append(self.classes_[node])
            node = previous[node]
        return [c for c in path[::-1] if _named(c)]

    def ancestors(self, iri: str, *, strict: bool = True) -> list[str]:
        """Named superclasses of a class, sorted (``strict`` leaves the class itself out)."""
        idx = self.index_.get(iri)
        if idx is None:
            return []
        return sorted(self.classes_[a] for a in self._ancestors[idx]
                      if _named(self.classes_[a]) and not (strict and a == idx))

    def descendants(self, iri: str, *, strict: bool = True) -> list[str]:
        """Named subclasses of a class, sorted (``strict`` leaves the class itself out)."""
        idx = self.index_.get(iri)
        if idx is None:
            return []
        return sorted(self.classes_[d] for d in self._descendant_ids(idx).tolist()
                      if _named(self.classes_[d]) and not (strict and d == idx))

    def _descendant_ids(self, idx: int) -> np.ndarray:
        """Sorted ids of a class and everything below it (cached for recent classes)."""
        found = self._descendants.get(idx)
        if found is None:
            if len(self._descendants) >= 256:
                self._descendants.clear()
            found = np.fromiter(reachable(idx, self._children), dtype=np.int64)
            found.sort()
            self._descendants[idx] = found
        return found

    def cover(self, iri: str) -> int:
        """How many kinds of thing a class covers, itself included, equivalent names counted
        once (its generality: knowrob:Knife ≡ semrob:Knife is one kind); 0 when unknown."""
        idx = self.index_.get(iri)
        if idx is None or not _named(iri):
            return 0
        found = self._covers.get(idx)
        if found is None:
            found = len({self._kind(d) for d in self._descendant_ids(idx).tolist()
                         if _named(self.classes_[d])})
            self._covers[idx] = found
        return found

    def cover_pairs(self) -> Iterable[tuple[str, int]]:
        """(class, cover) for every named class, in one pass over the closure."""
        names, counts, kinds = self.classes_, [0] * len(self.classes_), set()
        for d, ancestors in enumerate(self._ancestors):
            if not _named(names[d]):
                continue
            kind = self._kind(d)
            if kind in kinds:
                continue  # an equivalent name of a kind already counted
            kinds.add(kind)
            for a in ancestors:
                counts[a] += 1
        for idx, key in enumerate(names):
            if _named(key):
                self._covers[idx] = counts[idx]
                yield key, counts[idx]

    def _kind(self, idx: int) -> int:
        """The kind a class is: the first of its named equivalents (itself when it has none)."""
        ancestors = self._ancestors
        return min(e for e in ancestors[idx]
                   if idx in ancestors[e] and _named(self.classes_[e]))

    def instances(self, iri: str) -> list[str]:
        """Individuals typed with the class or any subclass of it (each once)."""
        idx = self.index_.get(iri)
        if idx is None:
            return []
        if self._members is None:
            self._members = _MemberIndex(self._instances, len(self.classes_))
        return self._members.gather(self._descendant_ids(idx))

    def types_of(self, individual: str) -> list[str]:
        """Every named class an individual belongs to, through subsumption."""
        direct = [c for c, members in self._instances.items() if individual in members]
        return sorted({self.classes_[a] for c in direct for a in self._ancestors[c]
                       if _named(self.classes_[a])})

    def closure_pairs(self, *, named_only: bool = True) -> Iterable[tuple[str, str]]:
        """Every (sub, super) pair of the reflexive-transitive closure."""
        names = self.classes_
        for sub, ancestors in enumerate(self._ancestors):
            if named_only and not _named(names[sub]):
                continue
            for sup in ancestors:
                if not named_only or _named(names[sup]):
                    yield names[sub], names[sup]

    def instance_pairs(self) -> Iterable[tuple[str, str]]:
        """Every direct (individual, class) typing."""
        for idx, members in self._instances.items():
            for individual in members:
                yield individual, self.classes_[idx]

    # --- batch form ----------------------------------------------------------------------------
    def ids(self, iris: Iterable[str]) -> np.ndarray:
        """Class ids for IRIs (-1 where unknown), for the batch form."""
        get = self.index_.get
        return np.fromiter((get(i, -1) for i in iris), dtype=np.int64)

    def subsumes_batch(self, sub_ids: np.ndarray, sup_ids: np.ndarray) -> np.ndarray:
        """Vectorised ``subsumes`` over arrays of class ids (-1 never subsumes)."""
        if self._batch is None:
            self._batch = _BatchIndex(self._ancestors)
        return self._batch.lookup(np.asarray(sub_ids, dtype=np.int64),
                                  np.asarray(sup_ids, dtype=np.int64))


class _MemberIndex:
    """Direct members of every class as arrays, so a subtree's members gather in one step."""

    def __init__(self, instances: dict[int, list[str]], n_classes: int) -> None:
        names: dict[str, int] = {}
        per_class = [[names.setdefault(m, len(names)) for m in instances.get(c, ())]
                     for c in range(n_classes)]
        self.names = np.array(list(names), dtype=object)  # gathered by C loops, not Python
        self.ptr, self.idx = _csr(per_class)
        # De-duplication is needed only when some individual has two asserted types.
        self.multi_typed = len(self.idx) > len(self.names)

    def gather(self, classes: np.ndarray) -> list[str]:
        starts, ends = self.ptr[classes], self.ptr[classes + 1]
        sizes = ends - starts
        total = int(sizes.sum())
        if total == 0:
            return []
        # positions start_i, start_i+1, ..., end_i-1 for every class, without a Python loop
        offsets = np.repeat(starts - np.concatenate(([0], np.cumsum(sizes)[:-1])), sizes)
        members = self.idx[np.arange(total) + offsets]
        if self.multi_typed:
            members = np.unique(members)
        return self.names[members].tolist()


CACHE_FORMAT = "semrob-taxonomy-1"


def _csr(rows: list) -> tuple[np.ndarray, np.ndarray]:
    counts = np.fromiter((len(r) for r in rows), dtype=np.int64, count=len(rows))
    ptr = np.zeros(len(rows) + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    idx = np.fromiter((x for r in rows for x in r), dtype=np.int32, count=int(ptr[-1]))
    return ptr, idx


def _uncsr(ptr: np.ndarray, idx: np.ndarray, kind) -> list:
    values = idx.tolist()
    bounds = ptr.tolist()
    return [kind(values[bounds[i]:bounds[i + 1]]) for i in range(len(bounds) - 1)]


def _blob(names: list[str]) -> np.ndarray:
    # IRIs never hold a newline (RFC 3987 forbids whitespace), so one joined text holds them all.
    return np.frombuffer("\n".join(names).encode("utf-8"), dtype=np.uint8)


def _unblob(blob: np.ndarray) -> list[str]:
    text = blob.tobytes().decode("utf-8")
    return text.split("\n") if text else []


class _BatchIndex:
    """Closure pairs as arrays: a packed bit matrix when small, sorted int64 keys otherwise."""

    def __init__(self, ancestors: list[frozenset[int]]) -> None:
        n = self.n = len(ancestors)
        counts = np.fromiter((len(a) for a in ancestors), dtype=np.int64, count=n)
        subs = np.repeat(np.arange(n, dtype=np.int64), counts)
        sups = np.fromiter((a for anc in ancestors for a in anc), dtype=np.int64,
                           count=int(counts.sum()))
        self.dense = n <= DENSE_LIMIT
        if self.dense:
            matrix = np.zeros((n, n), dtype=bool)
            matrix[subs, sups] = True
            self.bits = np.packbits(matrix, axis=1, bitorder="little")
        else:
            self.keys = np.sort(subs * n + sups)

    def lookup(self, sub: np.ndarray, sup: np.ndarray) -> np.ndarray:
        valid = (sub >= 0) & (sup >= 0) & (sub < self.n) & (sup < self.n)
        s = np.where(valid, sub, 0)
        p = np.where(valid, sup, 0)
        if self.dense:
            hit = (self.bits[s, p >> 3] >> (p & 7).astype(np.uint8)) & 1
            return hit.astype(bool) & valid
        q = s * self.n + p
        pos = np.minimum(np.searchsorted(self.keys, q), len(self.keys) - 1)
        return (self.keys[pos] == q) & valid


def _strongly_connected(parents: list[list[int]]) -> list[list[int]]:
    """Tarjan's algorithm, iterative (taxonomies are deep enough to break recursion)."""
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    on_stack: set[int] = set()
    stack: list[int] = []
    components: list[list[int]] = []
    counter = 0
    for root in range(len(parents)):
        if root in index:
            continue
        work = [(root, iter(parents[root]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, it = work[-1]
            advanced = False
            for nxt in it:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(parents[nxt])))
                    advanced = True
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == node:
                        break
                components.append(comp)
    return components


def taxonomy_triples(quads: Iterable[ox.Quad]) -> tuple[list[tuple[str, str]], set[str],
                                                        list[tuple[str, str]]]:
    """Subclass edges (equivalence both ways), declared classes and instance typings in quads."""
    sub_of, equivalent, rdf_type = vocab.RDFS_SUBCLASS_OF, vocab.OWL_EQUIVALENT_CLASS, vocab.RDF_TYPE
    class_types = {vocab.OWL_CLASS, vocab.RDFS_CLASS}
    edges: list[tuple[str, str]] = []
    classes: set[str] = set()
    types: list[tuple[str, str]] = []
    for q in quads:
        # A literal or an RDF 1.2 triple term says nothing of classes.
        if isinstance(q.object, (ox.Literal, ox.Triple)) or isinstance(q.subject, ox.Triple):
            continue
        p = q.predicate.value
        if p == sub_of:
            edges.append((_key(q.subject), _key(q.object)))
        elif p == equivalent:
            a, b = _key(q.subject), _key(q.object)
            edges += [(a, b), (b, a)]
        elif p == rdf_type and isinstance(q.subject, ox.NamedNode) and \
                isinstance(q.object, ox.NamedNode):
            cls = q.object.value
            if cls in class_types:
                classes.add(q.subject.value)
            elif not cls.startswith(_META_NAMESPACES):
                types.append((q.subject.value, cls))
    return list(dict.fromkeys(edges)), classes, list(dict.fromkeys(types))


def read_taxonomy_triples(store: Store) -> tuple[list[tuple[str, str]], set[str],
                                                 list[tuple[str, str]]]:
    """Subclass edges, declared classes and instance typings, read from every graph."""
    return taxonomy_triples(itertools.chain(
        store.quads(None, ox.NamedNode(vocab.RDFS_SUBCLASS_OF), None, None),
        store.quads(None, ox.NamedNode(vocab.OWL_EQUIVALENT_CLASS), None, None),
        store.quads(None, ox.NamedNode(vocab.RDF_TYPE), None, None)))
