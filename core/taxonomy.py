"""Class taxonomies: trees of named nodes whose leaves map to dataset label ids.

File format (``*.tree``), one node per line, ``#`` starts a comment::

    dataset: cityscapes
    # node      parent      label ids
    void        -           0
    bkg         -
    flat        bkg
    road        flat        7

``parent`` is ``-`` for a child of the implicit root (the root is not a class). Leaves list the
dataset ids they own (comma-separated); internal nodes list none. Every tree has a top-level leaf
``void``: the background class of class-incremental learning. Ids of the dataset that the tree does
not list are ignored (label 255).

Derived data follow one convention: the *inclusive* ancestor set A(v) = {v} ∪ ancestors(v) and the
inclusive descendant set D(v) = {v} ∪ descendants(v); depth 1 = child of the root.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from topics.builtin_files import BuiltinFiles
from topics.errors import ConfigError, TaxonomyError
from topics.label_specs import get_dataset

BACKGROUND = "void"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+\-]*$")

BUILTIN_TAXONOMIES: dict[tuple[str, str], str] = {
    ("cityscapes", "h6"): "cityscapes_h6.tree",
    ("cityscapes", "h4"): "cityscapes_h4.tree",
    ("cityscapes", "h2"): "cityscapes_h2.tree",
    ("cityscapes", "h3a"): "cityscapes_h3a.tree",
    ("cityscapes", "h4a"): "cityscapes_h4a.tree",
    ("cityscapes", "h5a"): "cityscapes_h5a.tree",
    ("mapillary", "h6"): "mapillary_h6.tree",
}
TAXONOMY_FILES = BuiltinFiles(kind="taxonomy", noun="tree", folder="taxonomies", builtins=BUILTIN_TAXONOMIES, error=TaxonomyError,
                              ignore_case=True)


@dataclass(frozen=True)
class TaxonomyNode:
    """One node: its unique name, its parent's name (None under the root) and, for leaves, its ids."""

    name: str
    parent: str | None
    label_ids: tuple[int, ...] = ()


@dataclass(frozen=True, eq=False)
class Taxonomy:
    """A validated tree. ``nodes`` are stored in pre-order (parents first, siblings in file order).

    Raises ``TaxonomyError`` naming ``source`` and the offending node when the tree is malformed.
    """

    name: str
    dataset: str
    nodes: tuple[TaxonomyNode, ...]
    source: str = "<memory>"
    lines: dict[str, int] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        _check_names(self)
        object.__setattr__(self, "nodes", _preorder(self))
        _check_labels(self)

    def where(self, name: str) -> str:
        """``source:line`` of a node, for error messages."""
        line = self.lines.get(name)
        return f"{self.source}:{line}" if line else self.source

    # -- indexing -------------------------------------------------------------------------------
    @cached_property
    def index(self) -> dict[str, int]:
        return {node.name: i for i, node in enumerate(self.nodes)}

    def node_index(self, name: str) -> int:
        """Index of the node called ``name``; ``TaxonomyError`` listing close names otherwise."""
        try:
            return self.index[name]
        except KeyError:
            close = [n for n in self.index if name in n or n in name][:5]
            hint = f"; similar: {', '.join(close)}" if close else ""
            raise TaxonomyError(f"{self.source}: no node named {name!r} in taxonomy {self.name!r}{hint}") from None

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(node.name for node in self.nodes)

    def __len__(self) -> int:
        return len(self.nodes)

    # -- structure ------------------------------------------------------------------------------
    @cached_property
    def parent_index(self) -> np.ndarray:
        """(K,) int64: index of each node's parent, -1 under the root."""
        return np.array([-1 if n.parent is None else self.index[n.parent] for n in self.nodes], dtype=np.int64)

    @cached_property
    def children(self) -> tuple[tuple[int, ...], ...]:
        kids: list[list[int]] = [[] for _ in self.nodes]
        for i, p in enumerate(self.parent_index):
            if p >= 0:
                kids[p].append(i)
        return tuple(tuple(k) for k in kids)

    @cached_property
    def depth(self) -> np.ndarray:
        """(K,) int64: 1 for children of the root, parent depth + 1 below."""
        depth = np.zeros(len(self.nodes), dtype=np.int64)
        for i, p in enumerate(self.parent_index):  # pre-order: the parent is already set
            depth[i] = 1 if p < 0 else depth[p] + 1
        return depth

    @property
    def max_depth(self) -> int:
        return int(self.depth.max())

    @cached_property
    def leaves(self) -> tuple[int, ...]:
        return tuple(i for i, kids in enumerate(self.children) if not kids)

    @cached_property
    def background(self) -> int:
        return self.index[BACKGROUND]

    @cached_property
    def ancestor_matrix(self) -> np.ndarray:
        """(K, K) bool: ``[i, j]`` is True when j ∈ A(i), the inclusive ancestors of i."""
        k = len(self.nodes)
        matrix = np.eye(k, dtype=bool)
        for i, p in enumerate(self.parent_index):
            if p >= 0:
                matrix[i] |= matrix[p]
        return matrix

    @property
    def descendant_matrix(self) -> np.ndarray:
        """(K, K) bool: ``[i, j]`` is True when j ∈ D(i), the inclusive descendants of i."""
        return self.ancestor_matrix.T

    def ancestors(self, i: int) -> tuple[int, ...]:
        """Inclusive ancestors of node ``i``, from the top level down to ``i``."""
        return tuple(int(j) for j in np.flatnonzero(self.ancestor_matrix[i]))

    @cached_property
    def levels(self) -> tuple[tuple[int, ...], ...]:
        """Node indices per depth: ``levels[0]`` holds depth 1 (children of the root)."""
        return tuple(tuple(int(i) for i in np.flatnonzero(self.depth == d)) for d in range(1, self.max_depth + 1))

    @cached_property
    def sibling_groups(self) -> tuple[tuple[int, ...], ...]:
        """Children of the root, then the children of every internal node, in pre-order."""
        root = tuple(i for i, p in enumerate(self.parent_index) if p < 0)
        return (root,) + tuple(kids for kids in self.children if kids)

    @cached_property
    def subtree_ids(self) -> tuple[frozenset[int], ...]:
        """Dataset ids owned by the leaves below (and including) each node."""
        owned = [set(n.label_ids) for n in self.nodes]
        for i in reversed(range(len(self.nodes))):  # children come after parents in pre-order
            p = self.parent_index[i]
            if p >= 0:
                owned[p] |= owned[i]
        return tuple(frozenset(s) for s in owned)

    @cached_property
    def leaf_of_id(self) -> dict[int, int]:
        """Dataset id -> index of the leaf that owns it."""
        return {label_id: i for i, node in enumerate(self.nodes) for label_id in node.label_ids}

    # -- serialisation --------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-able form, stored in checkpoints and ONNX metadata."""
        return {
            "name": self.name,
            "dataset": self.dataset,
            "nodes": [[n.name, n.parent, list(n.label_ids)] for n in self.nodes],
        }

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> Taxonomy:
        try:
            nodes = tuple(TaxonomyNode(str(n), None if p is None else str(p), tuple(int(i) for i in ids)) for n, p, ids in data["nodes"])
            return cls(name=str(data["name"]), dataset=str(data["dataset"]), nodes=nodes, source=source)
        except (KeyError, TypeError, ValueError) as exc:
            raise TaxonomyError(f"{source}: malformed taxonomy record ({exc})") from None

    def to_text(self) -> str:
        """The tree in the ``*.tree`` file format (parses back to an equal tree)."""
        width = max(len(n) for n in self.names) + 2
        rows = [f"name: {self.name}", f"dataset: {self.dataset}"]
        for n in self.nodes:
            ids = ",".join(str(i) for i in n.label_ids)
            rows.append(f"{n.name:<{width}}{n.parent or '-':<{width}}{ids}".rstrip())
        return "\n".join(rows) + "\n"

    def fingerprint(self) -> str:
        """Canonical JSON of the tree; equal fingerprints mean the same classes and structure."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))


def _check_names(tax: Taxonomy) -> None:
    seen: set[str] = set()
    for node in tax.nodes:
        if not _NAME.match(node.name):
            raise TaxonomyError(f"{tax.where(node.name)}: node name {node.name!r} may only use letters, digits and _.+-")
        if node.name in seen:
            raise TaxonomyError(f"{tax.where(node.name)}: duplicate node name {node.name!r}; names must be unique")
        seen.add(node.name)
    for node in tax.nodes:
        if node.parent is not None and node.parent not in seen:
            raise TaxonomyError(f"{tax.where(node.name)}: node {node.name!r} names an unknown parent {node.parent!r}")
    if not tax.nodes:
        raise TaxonomyError(f"{tax.source}: the taxonomy has no nodes")


def _preorder(tax: Taxonomy) -> tuple[TaxonomyNode, ...]:
    """Order nodes parents-first; nodes never reached from the root lie on a cycle."""
    by_parent: dict[str | None, list[TaxonomyNode]] = {}
    for node in tax.nodes:
        by_parent.setdefault(node.parent, []).append(node)
    ordered: list[TaxonomyNode] = []
    stack = list(reversed(by_parent.get(None, [])))
    while stack:
        node = stack.pop()
        ordered.append(node)
        stack.extend(reversed(by_parent.get(node.name, [])))
    if len(ordered) != len(tax.nodes):
        reached = {n.name for n in ordered}
        stuck = next(n for n in tax.nodes if n.name not in reached)
        raise TaxonomyError(f"{tax.where(stuck.name)}: node {stuck.name!r} is on a cycle of parents ({_cycle_of(stuck.name, tax)})")
    return tuple(ordered)


def _cycle_of(start: str, tax: Taxonomy) -> str:
    parent = {n.name: n.parent for n in tax.nodes}
    path = [start]
    while (nxt := parent[path[-1]]) is not None and nxt not in path:
        path.append(nxt)
    return " -> ".join(path + [nxt]) if nxt is not None else " -> ".join(path)


def _check_labels(tax: Taxonomy) -> None:
    try:
        spec = get_dataset(tax.dataset)
    except ConfigError as exc:
        raise TaxonomyError(f"{tax.source}: {exc}") from None
    has_children = {n.parent for n in tax.nodes}
    owner: dict[int, str] = {}
    for node in tax.nodes:
        if node.name in has_children and node.label_ids:
            raise TaxonomyError(f"{tax.where(node.name)}: internal node {node.name!r} lists label ids; only leaves carry ids")
        if node.name not in has_children and not node.label_ids:
            raise TaxonomyError(f"{tax.where(node.name)}: leaf {node.name!r} has no label id")
        for label_id in node.label_ids:
            if label_id not in spec.pixel_ids:
                raise TaxonomyError(f"{tax.where(node.name)}: node {node.name!r} lists id {label_id}, which is not a {spec.name} label id")
            if label_id in owner:
                raise TaxonomyError(f"{tax.where(node.name)}: label id {label_id} is mapped twice ({owner[label_id]!r} and {node.name!r})")
            owner[label_id] = node.name
    background = next((n for n in tax.nodes if n.name == BACKGROUND), None)
    if background is None or background.parent is not None or background.name in has_children:
        raise TaxonomyError(f"{tax.source}: the taxonomy needs a top-level leaf named {BACKGROUND!r} (the background class)")


def parse_taxonomy(text: str, source: str = "<text>", default_name: str = "custom") -> Taxonomy:
    """Parse the ``*.tree`` format; errors name ``source`` and the line."""
    header: dict[str, str] = {}
    nodes: list[TaxonomyNode] = []
    lines: dict[str, int] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if tokens[0].endswith(":"):
            key = tokens[0][:-1]
            if key not in ("name", "dataset") or len(tokens) != 2:
                raise TaxonomyError(f"{source}:{number}: expected 'name: NAME' or 'dataset: DATASET', got {line!r}")
            header[key] = tokens[1]
            continue
        if len(tokens) < 2:
            raise TaxonomyError(f"{source}:{number}: expected 'NODE PARENT [IDS]', got {line!r}")
        name, parent = tokens[0], tokens[1]
        ids = _parse_ids("".join(tokens[2:]), f"{source}:{number}")
        if name in lines:
            raise TaxonomyError(f"{source}:{number}: duplicate node name {name!r} (first on line {lines[name]})")
        lines[name] = number
        nodes.append(TaxonomyNode(name, None if parent == "-" else parent, ids))
    if "dataset" not in header:
        raise TaxonomyError(f"{source}: missing header line 'dataset: cityscapes|mapillary'")
    return Taxonomy(name=header.get("name", default_name), dataset=header["dataset"], nodes=tuple(nodes), source=source, lines=lines)


def _parse_ids(text: str, where: str) -> tuple[int, ...]:
    if not text:
        return ()
    try:
        return tuple(int(part) for part in text.split(","))
    except ValueError:
        raise TaxonomyError(f"{where}: label ids must be comma-separated integers, got {text!r}") from None


def load_taxonomy(spec: str | Path, dataset: str) -> Taxonomy:
    """Load a built-in tree by name (``h6``, ``h2``, ..., any case) or a ``*.tree`` file by path."""
    return TAXONOMY_FILES.load(spec, dataset, lambda text, source, name: parse_taxonomy(text, source=source, default_name=name))
