import numpy as np
import pytest

from topics.errors import ConfigError, TaxonomyError
from topics.taxonomy import BUILTIN_TAXONOMIES, Taxonomy, load_taxonomy, parse_taxonomy

TINY = """\
name: tiny
dataset: cityscapes
# children may come before their parents in the file
road      flat     7
void      -        0
flat      -
vehicle   -
car       vehicle  26
truck     vehicle  27
"""


@pytest.mark.parametrize(
    ("dataset", "name", "depth", "nodes"),
    [
        ("cityscapes", "h6", 6, 36),
        ("cityscapes", "h4", 4, 32),
        ("cityscapes", "h2", 2, 26),
        ("cityscapes", "h3a", 3, 28),
        ("cityscapes", "h4a", 4, 32),
        ("cityscapes", "h5a", 5, 37),
        ("mapillary", "h6", 6, 146),
    ],
)
def test_builtin_tree_has_stated_depth_and_node_count(dataset, name, depth, nodes):
    tax = load_taxonomy(name, dataset)
    assert (tax.max_depth, len(tax)) == (depth, nodes)


def test_builtins_are_all_listed_in_the_depth_table():
    assert len(BUILTIN_TAXONOMIES) == 7


def test_cityscapes_trees_cover_the_19_evaluated_classes_and_void():
    for name in ("h6", "h4", "h2", "h3a", "h4a", "h5a"):
        tax = load_taxonomy(name, "cityscapes")
        assert sorted(tax.leaf_of_id) == [0, 7, 8, 11, 12, 13, 17, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 31, 32, 33]


def test_mapillary_tree_has_111_classes_plus_void():
    tax = load_taxonomy("h6", "mapillary")
    assert len(tax.leaves) == 112
    assert tax.nodes[tax.background].label_ids == (118, 119, 120, 121, 122, 123)


def test_ablation_trees_follow_their_rules():
    h3a = load_taxonomy("h3a", "cityscapes")
    assert {int(h3a.depth[i]) for i in h3a.leaves if i != h3a.background} == {3}
    h4a = load_taxonomy("h4a", "cityscapes")
    assert max(len(k) for k in h4a.children) == 3
    h5a = load_taxonomy("h5a", "cityscapes")
    assert max(len(k) for k in h5a.children) == 2


def test_inclusive_ancestors_of_truck_run_from_top_level_to_truck():
    tax = load_taxonomy("h6", "cityscapes")
    names = [tax.names[i] for i in tax.ancestors(tax.index["truck"])]
    assert names == ["obstacle", "dynamic", "vehicle", "four-wheeled", "commercial", "truck"]


def test_descendant_matrix_is_the_transpose_and_both_are_inclusive():
    tax = load_taxonomy("h6", "cityscapes")
    assert np.array_equal(tax.descendant_matrix, tax.ancestor_matrix.T)
    assert tax.ancestor_matrix.diagonal().all()
    vehicle = tax.index["vehicle"]
    below = {tax.names[j] for j in np.flatnonzero(tax.descendant_matrix[vehicle])}
    assert below == {"vehicle", "four-wheeled", "car", "commercial", "truck", "bus", "train", "two-wheeled", "motorcycle", "bicycle"}


def test_levels_sibling_groups_and_subtree_ids():
    tax = load_taxonomy("h6", "cityscapes")
    assert [tax.names[i] for i in tax.levels[0]] == ["void", "bkg", "obstacle"]
    assert [tax.names[i] for i in tax.children[tax.index["vehicle"]]] == ["four-wheeled", "train", "two-wheeled"]
    assert tax.sibling_groups[0] == tax.levels[0]
    assert sum(len(g) for g in tax.sibling_groups) == len(tax)
    assert tax.subtree_ids[tax.index["vehicle"]] == {26, 27, 28, 31, 32, 33}
    assert [tax.names[i] for i in tax.levels[5]] == ["truck", "bus"]


def test_nodes_are_stored_parents_first_whatever_the_file_order():
    tax = parse_taxonomy(TINY)
    assert tax.names == ("void", "flat", "road", "vehicle", "car", "truck")
    assert all(p < i for i, p in enumerate(tax.parent_index) if p >= 0)


def test_text_and_dict_round_trips_keep_the_tree():
    tax = load_taxonomy("h6", "cityscapes")
    again = parse_taxonomy(tax.to_text())
    assert again.fingerprint() == tax.fingerprint()
    assert Taxonomy.from_dict(tax.to_dict()).fingerprint() == tax.fingerprint()


BAD_TREES = {
    "cycle": ("void - 0\na b\nb a\nc b 7\n", "cycle"),
    "duplicate": ("void - 0\nroad - 7\nroad - 8\n", "duplicate node name 'road'"),
    "leaf without id": ("void - 0\nflat -\nroad flat\n", "leaf 'road' has no label id"),
    "id twice": ("void - 0\nroad - 7\nsidewalk - 7\n", "label id 7 is mapped twice"),
    "unknown id": ("void - 0\nroad - 99\n", "id 99, which is not a cityscapes label id"),
    "unknown parent": ("void - 0\nroad flat 7\n", "unknown parent 'flat'"),
    "internal with ids": ("void - 0\nflat - 6\nroad flat 7\n", "internal node 'flat' lists label ids"),
    "no void": ("road - 7\n", "top-level leaf named 'void'"),
    "bad ids": ("void - 0\nroad - 7;8\n", "comma-separated integers"),
    "bad name": ("void - 0\nro/ad - 7\n", "may only use"),
}


@pytest.mark.parametrize("case", sorted(BAD_TREES))
def test_malformed_tree_is_refused_naming_file_and_node(case, tmp_path):
    body, message = BAD_TREES[case]
    path = tmp_path / "bad.tree"
    path.write_text("dataset: cityscapes\n" + body)
    with pytest.raises(TaxonomyError) as err:
        load_taxonomy(path, "cityscapes")
    assert message in str(err.value)
    assert str(path) in str(err.value)


def test_cycle_error_names_a_node_on_the_cycle_and_its_line(tmp_path):
    path = tmp_path / "cycle.tree"
    path.write_text("dataset: cityscapes\nvoid - 0\na b\nb a\n")
    with pytest.raises(TaxonomyError, match=r"cycle.tree:3: node 'a' is on a cycle of parents \(a -> b -> a\)"):
        load_taxonomy(path, "cityscapes")


def test_tree_of_another_dataset_is_refused(tmp_path):
    path = tmp_path / "m.tree"
    path.write_text("dataset: mapillary\nvoid - 123\n")
    with pytest.raises(TaxonomyError, match="for dataset 'mapillary'"):
        load_taxonomy(path, "cityscapes")


def test_missing_dataset_header_is_refused():
    with pytest.raises(TaxonomyError, match="missing header line 'dataset"):
        parse_taxonomy("void - 0\n")


def test_unknown_builtin_name_lists_the_choices():
    with pytest.raises(ConfigError, match="h6, h4, h2, h3a, h4a, h5a"):
        load_taxonomy("h7", "cityscapes")
