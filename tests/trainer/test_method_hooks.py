"""What each method trains: its class space per step and its training steps (no branches on names)."""

import numpy as np
import pytest

from topics.protocol import load_protocol, plan_protocol
from topics.taxonomy import load_taxonomy
from topics.trainer.choices import MethodName
from topics.trainer.config import OptimConfig, ScheduleConfig
from topics.trainer.methods import METHODS, make_method
from topics.trainer.run_config import RunConfig

STEPS = plan_protocol(load_protocol("14-1", "cityscapes"), load_taxonomy("h6", "cityscapes"))
SCHEDULE, OPTIM = ScheduleConfig(epochs_base=3, epochs_incremental=2, batch_size=4), OptimConfig(lr_base=0.1, lr_incremental=0.01)
IMAGES = [np.arange(40), *[np.arange(i, i + 9) for i in range(len(STEPS) - 1)]]


def method(name, **options):
    return make_method(name, RunConfig(method=name, method_options=options).options)


def test_the_command_line_choices_are_the_registry():
    assert {m.value for m in MethodName} == set(METHODS)


@pytest.mark.parametrize("name", ["finetune", "mib", "plop", "mib-awt", "dkd", "microseg"])
def test_flat_methods_train_one_channel_per_labelled_class_at_every_step(name):
    steps = method(name).training_steps(STEPS, IMAGES, np.arange(60), SCHEDULE, OPTIM)
    assert [s.space.step for s in steps] == [s.step for s in STEPS]
    assert all(s.space.flat and s.space.names == tuple(STEPS[i].names[c] for c in STEPS[i].known_labelled) for i, s in enumerate(steps))
    assert [s.epochs for s in steps] == [3] + [2] * (len(STEPS) - 1) and [s.lr for s in steps] == [0.1] + [0.01] * (len(STEPS) - 1)
    assert all(s.images is IMAGES[i] for i, s in enumerate(steps))


def test_topics_trains_the_taxonomy_nodes_of_every_step():
    steps = method("topics").training_steps(STEPS, IMAGES, np.arange(60), SCHEDULE, OPTIM)
    assert [s.space for s in steps] == list(STEPS)


@pytest.mark.parametrize("hierarchical", [True, False])
def test_joint_trains_the_last_step_once_on_every_image_for_the_incremental_iterations(hierarchical):
    (step,) = method("joint", hierarchical=hierarchical).training_steps(STEPS, IMAGES, np.arange(60), SCHEDULE, OPTIM)
    assert step.space.step == STEPS[-1].step and step.space.num_old == 0 and step.space.flat is not hierarchical
    assert step.space.labelled == step.space.known_labelled and len(step.images) == 60 and step.lr == 0.1
    iterations = 3 * (40 // 4) + 2 * (9 // 4) * (len(STEPS) - 1)  # 30 + 5 steps of 4
    assert (step.epochs - 1) * 15 < iterations <= step.epochs * 15
