import numpy as np
import pytest

from topics.errors import ConfigError, ProtocolError
from topics.protocol import BUILTIN_PROTOCOLS, Protocol, load_protocol, parse_protocol, plan_protocol
from topics.taxonomy import load_taxonomy

# New nodes per task (labelled classes plus the internal nodes they bring). These equal the
# per-task node counts of the TOPICS task files (method.md, Appendix A) except where noted.
NEW_NODES = {
    ("cityscapes", "14-1"): [29, 2, 1, 1, 2, 1],
    # the reference adds 'dynamic' in the base task although no base class lies below it; we add
    # it with its first class, person (so 21 and 3 instead of 22 and 2)
    ("cityscapes", "10-1"): [21, 1, 3, 1, 3, 2, 1, 1, 2, 1],
    ("cityscapes", "7-18h"): [13, 23],
    ("cityscapes", "7-5-4h"): [13, 6, 6, 6, 5],
    # Mapillary: our tree drops the childless 'metal' node (reference base counts are one higher),
    # and internal nodes enter with their first class: construction-flat in 51-30 task 2 (reference
    # 74/36/37) and 'long' in 71-10 task 5 (reference 96/14/12/15/10)
    ("mapillary", "51-30"): [72, 37, 37],
    ("mapillary", "71-10"): [95, 14, 12, 14, 11],
    ("mapillary", "39-84h"): [51, 95],
    ("mapillary", "39-21h"): [51, 25, 23, 25, 22],
}
LABELLED = {
    ("cityscapes", "14-1"): [15, 1, 1, 1, 1, 1],
    ("cityscapes", "10-1"): [11] + [1] * 9,
    ("cityscapes", "7-18h"): [8, 18],
    ("cityscapes", "7-5-4h"): [8, 5, 5, 4, 4],
    ("mapillary", "51-30"): [52, 30, 30],
    ("mapillary", "71-10"): [72, 10, 10, 10, 10],
    ("mapillary", "39-84h"): [40, 84],
    ("mapillary", "39-21h"): [40, 22, 20, 22, 20],
}


def plan(dataset, name, taxonomy="h6"):
    return plan_protocol(load_protocol(name, dataset), load_taxonomy(taxonomy, dataset))


@pytest.mark.parametrize("key", sorted(BUILTIN_PROTOCOLS))
def test_new_node_and_labelled_counts_per_task(key):
    steps = plan(*key)
    assert [s.num_classes - s.num_old for s in steps] == NEW_NODES[key]
    assert [len(s.labelled) for s in steps] == LABELLED[key]


@pytest.mark.parametrize("key", sorted(BUILTIN_PROTOCOLS))
def test_channels_only_grow_background_first_parents_before_children(key):
    steps = plan(*key)
    for previous, step in zip(steps, steps[1:]):
        assert step.classes[: step.num_old] == previous.classes
    for step in steps:
        assert step.names[0] == "void"
        assert all(p < c for c, p in enumerate(step.parent) if p >= 0)


@pytest.mark.parametrize("key", sorted(BUILTIN_PROTOCOLS))
def test_after_the_last_step_every_class_is_a_candidate(key):
    final = plan(*key)[-1]
    assert len(final.candidates) == len(load_taxonomy("h6", key[0]).leaves)


def test_14_1_overlapped_training_labels_only_the_current_task():
    steps = plan("cityscapes", "14-1")
    base, truck_step = steps[0], steps[1]
    road, truck = base.names.index("road"), truck_step.names.index("truck")
    assert base.train_lut[7] == road and base.eval_lut[7] == road
    assert base.train_lut[27] == 0, "a future class is background while training"
    assert base.eval_lut[27] == 255, "a future class is not scored"
    assert base.train_lut[1] == 255 and base.eval_lut[1] == 255, "ego vehicle is ignored"
    assert base.train_lut[0] == 0 and base.eval_lut[0] == 0
    assert truck_step.train_lut[27] == truck and truck_step.eval_lut[27] == truck
    assert truck_step.train_lut[7] == 0, "an old class is background while training"
    assert truck_step.eval_lut[7] == road


def test_hierarchical_parent_stands_for_its_children_until_refined():
    steps = plan("cityscapes", "7-18h")
    flat = steps[0].names.index("flat")
    assert steps[0].eval_lut[7] == steps[0].eval_lut[8] == flat
    assert steps[0].train_lut[7] == flat
    assert steps[1].eval_lut[7] == steps[1].names.index("road")
    assert flat not in steps[1].candidates, "a fully refined parent is no longer predicted"


def test_partly_refined_parent_stays_a_candidate_and_decodes_with_its_known_children():
    step = plan("cityscapes", "7-5-4h")[3]
    vehicle, four = step.names.index("vehicle"), step.names.index("four-wheeled")
    assert [i for i in range(256) if step.eval_lut[i] == vehicle] == [28, 31, 32, 33]
    row = step.decode_matrix[step.candidates.index(vehicle)]
    c = step.num_classes
    assert {step.names[j] for j in np.flatnonzero(row[:c])} == {"obstacle", "dynamic", "vehicle"}
    assert {step.names[j] for j in np.flatnonzero(row[c:])} == {step.names[four]}
    car_row = step.decode_matrix[step.candidates.index(step.names.index("car"))]
    assert not car_row[c:].any(), "a leaf decodes with its ancestors only"


def test_classes_of_task_groups_labelled_channels_by_task():
    final = plan("cityscapes", "14-1")[-1]
    assert [final.names[c] for c in final.classes_of_task(3)] == ["train"]
    assert len(final.classes_of_task(0)) == 15


def test_protocol_round_trips_through_dict():
    protocol = load_protocol("7-5-4h", "cityscapes")
    assert Protocol.from_dict(protocol.to_dict()) == protocol


def test_protocols_work_on_other_taxonomies():
    for tree in ("h2", "h4", "h3a", "h4a", "h5a"):
        assert len(plan("cityscapes", "14-1", tree)[-1].candidates) == 20


HEADER = "name: x\ndataset: cityscapes\nsetting: background\n"
BAD = {
    "unknown class": (HEADER + "task: void road\ntask: hovercraft\n", "'hovercraft', which taxonomy"),
    "twice": (HEADER + "task: void road\ntask: road\n", "'road' is labelled twice"),
    "coarsen": (HEADER + "task: void road\ntask: flat\n", "tasks may only refine"),
    "owns nothing": (HEADER + "task: void road sidewalk flat\n", "'flat', which owns no label id"),
    "no void": (HEADER + "task: road\n", "must label the background class"),
    "bad setting": ("name: x\ndataset: cityscapes\nsetting: sideways\ntask: void\n", "setting must be"),
    "no header": ("task: void\n", "missing header line 'name"),
    "bad line": (HEADER + "tsk: void\n", "expected 'name:'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_malformed_protocol_is_refused_with_a_named_culprit(case, tmp_path):
    text, message = BAD[case]
    path = tmp_path / "bad.protocol"
    path.write_text(text)
    with pytest.raises(ProtocolError) as err:
        plan_protocol(load_protocol(path, "cityscapes"), load_taxonomy("h6", "cityscapes"))
    assert message in str(err.value)


def test_unknown_builtin_protocol_lists_the_choices():
    with pytest.raises(ConfigError, match="14-1, 10-1, 7-18h, 7-5-4h"):
        load_protocol("15-1", "cityscapes")


def test_parse_reads_tasks_in_order():
    protocol = parse_protocol(HEADER + "task: void road  # base\n\ntask: car\n")
    assert protocol.tasks == (("void", "road"), ("car",))


def test_flattened_step_keeps_only_labelled_classes_with_the_same_meaning():
    step = plan("cityscapes", "7-5-4h")[3]
    flat = step.flattened()
    assert flat.num_classes == len(step.known_labelled)
    assert flat.names[0] == "void" and "bkg" not in flat.names
    for label_id in range(256):
        hier, fl = step.eval_lut[label_id], flat.eval_lut[label_id]
        assert (hier == 255) == (fl == 255)
        if fl != 255:
            assert flat.names[fl] == step.names[hier]
    assert [flat.names[c] for c in flat.candidates] == [step.names[c] for c in step.candidates]
    assert (flat.decode_matrix[:, : flat.num_classes].sum(axis=1) == 1).all(), "flat decisions rank single channels"
    assert flat.num_old == len(plan("cityscapes", "7-5-4h")[2].known_labelled)
